"""The OpenCV peer of ``twoview run``, as a whole process: SIFT + Lowe's ratio test +
findEssentialMat (USAC_MAGSAC) + recoverPose on one pair.  Used by bench_startup.py.

Usage: python bench/opencv_peer.py IMG1 IMG2 CALIB   (prints R and t, x2 = R x1 + t)
"""

import sys

import cv2
import numpy as np


def main(img1: str, img2: str, calib: str) -> None:
    fs = cv2.FileStorage(calib, cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    dist = fs.getNode("distortion_coefficients").mat()
    g1, g2 = (cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p in (img1, img2))
    sift = cv2.SIFT_create(nfeatures=8000)
    k1, d1 = sift.detectAndCompute(g1, None)
    k2, d2 = sift.detectAndCompute(g2, None)
    matches = cv2.BFMatcher(cv2.NORM_L2).knnMatch(d1, d2, k=2)
    good = [m for m, n in (p for p in matches if len(p) == 2) if m.distance < 0.8 * n.distance]
    a = cv2.undistortPoints(np.float64([k1[m.queryIdx].pt for m in good]).reshape(-1, 1, 2), K, dist)
    b = cv2.undistortPoints(np.float64([k2[m.trainIdx].pt for m in good]).reshape(-1, 1, 2), K, dist)
    E, mask = cv2.findEssentialMat(a, b, np.eye(3), cv2.USAC_MAGSAC, 0.999, 1.0 / K[0, 0])
    _, R, t, _ = cv2.recoverPose(E, a, b, np.eye(3), mask=mask)
    print(np.array2string(R, precision=6), np.array2string(t.ravel(), precision=6))


if __name__ == "__main__":
    main(*sys.argv[1:4])

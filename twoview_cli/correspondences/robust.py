"""Robust outlier rejection before the linear algorithm: MAGSAC++ (OpenCV USAC) on the
essential matrix of the calibrated samples; the paper's algorithm then uses all inliers."""

import numpy as np


def essential_inliers(x1_n: np.ndarray, x2_n: np.ndarray, threshold_n: float, seed: int = 0,
                      confidence: float = 0.9999) -> np.ndarray:
    """Inlier mask (N,) bool of MAGSAC++ on calibrated coordinates (N, 2).

    threshold_n: inlier threshold in focal units (pixels / focal length).
    """
    import cv2
    if len(x1_n) < 5:
        return np.zeros(len(x1_n), bool)
    cv2.setRNGSeed(int(seed))
    E, mask = cv2.findEssentialMat(x1_n, x2_n, np.eye(3), method=cv2.USAC_MAGSAC,
                                   prob=confidence, threshold=float(threshold_n))
    if E is None or mask is None:
        return np.zeros(len(x1_n), bool)
    return mask.ravel().astype(bool)

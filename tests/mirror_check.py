"""SIFT descriptors computed on the mirrored image at the mirrored keypoints: what
correspondences.mirror.mirrored_descriptors must reproduce (tests/test_mirror.py and
bench/bench_mirror.py)."""

import cv2
import numpy as np

from twoview_cli.correspondences.mirror import mirrored_points


def descriptors_on_flip(r: np.ndarray, n_features: int = 2000):
    """SIFT on r (uint8 grey), and the descriptors computed on r flipped left-right at the
    mirrored keypoints (position mirrored_points, angle 180 - angle, same size and octave).
    -> (keypoints, descriptors (M, 128), mirrored image's descriptors (M, 128))."""
    sift = cv2.SIFT_create(nfeatures=n_features)
    k, d = sift.detectAndCompute(r, None)
    q = mirrored_points(np.float64([p.pt for p in k]), r.shape[1])
    km = [cv2.KeyPoint(float(x), float(y), p.size, (180.0 - p.angle) % 360.0, p.response,
                       p.octave, p.class_id) for (x, y), p in zip(q, k)]
    km2, dm = sift.compute(np.ascontiguousarray(r[:, ::-1]), km)
    assert len(km2) == len(km), "OpenCV dropped mirrored keypoints"
    return k, d, dm

"""The adapter to pycolmap (the only pycolmap importer): its relative pose on our correspondences."""

import numpy as np


def _colmap_camera(K, width, height):
    """A COLMAP PINHOLE camera for K.  COLMAP puts the pixel origin at the corner of the
    top-left pixel, OpenCV at its centre: COLMAP's principal point is cx + 0.5, cy + 0.5."""
    import pycolmap
    return pycolmap.Camera(model="PINHOLE", width=int(width), height=int(height),
                           params=[K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5])


def _to_colmap_px(x_n, K):
    """Calibrated coordinates (N, 2) -> undistorted COLMAP pixel coordinates (N, 2)."""
    return np.ascontiguousarray(x_n * [K[0, 0], K[1, 1]] + [K[0, 2] + 0.5, K[1, 2] + 0.5])


def colmap_relative_pose(x1_n: np.ndarray, x2_n: np.ndarray, K1: np.ndarray, size1: tuple[int, int],
                         K2: np.ndarray, size2: tuple[int, int], max_error_px: float):
    """pycolmap ``estimate_relative_pose`` (LO-RANSAC) + ``refine_relative_pose`` on the same
    undistorted correspondences.

    x1_n, x2_n (N, 2): calibrated coordinates; K1, K2 (3, 3) and (width, height) of the
    undistorted images; max_error_px: RANSAC threshold in pixels.
    Returns (R (3, 3), t (3,) unit, n_inliers) with ``x2 = R x1 + t`` (cam2_from_cam1), or
    None when COLMAP finds no pose.
    """
    import pycolmap
    cam1, cam2 = _colmap_camera(K1, *size1), _colmap_camera(K2, *size2)
    a, b = _to_colmap_px(x1_n, K1), _to_colmap_px(x2_n, K2)
    opts = pycolmap.RANSACOptions()
    opts.max_error = float(max_error_px)
    opts.random_seed = 0
    est = pycolmap.estimate_relative_pose(cam1, a, cam2, b, opts)
    if est is None:
        return None
    mask = np.asarray(est["inlier_mask"], bool).reshape(-1, 1)
    ref = pycolmap.refine_relative_pose(est["cam2_from_cam1"], cam1, a, cam2, b, mask)
    pose = (ref or est)["cam2_from_cam1"]
    R = np.asarray(pose.rotation.matrix())
    t = np.asarray(pose.translation, float)
    return R, t / np.linalg.norm(t), int(mask.sum())

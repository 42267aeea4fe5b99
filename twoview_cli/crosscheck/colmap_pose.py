"""The pycolmap adapter of the cross-check: COLMAP's own relative pose (LO-RANSAC over all
matches, then its non-linear refinement on the inliers) with COLMAP's own camera model of the
calibration, distortion included.

Pixel conventions: our pixels have their origin at the centre of the top-left pixel (OpenCV);
COLMAP's at its corner, so a point is handed over as x_px + 0.5 (and the camera's principal
point is cx + 0.5, colmap.colmap_camera_from_calibration)."""

from dataclasses import dataclass

import numpy as np

from ..calibration import Calibration, mean_focal_px
from ..errors import InputError
from ..motion.linalg import homogeneous, skew
from ..motion.refine import sampson_residuals
from .matches import Matches

#: Inliers are trimmed to Sampson distances below this many robust std.
TRIM = 3.0
#: COLMAP's RANSAC stops after this many trials once its confidence (0.9999, times its
#: dyn_num_trials_multiplier 3) is reached; COLMAP's default 1000 costs ~0.1 s per pair.
MIN_TRIALS = 100
#: ... and after at most this many (COLMAP's default, 100 000, took 10 s on a weak pair, the masked
#: fountain 0006-0010: 17 of 95 matches inliers, so the confidence is never reached).  At 30 %
#: inliers 10 000 trials find an all-inlier sample with probability 1 - 3e-11; at 18 %, 85 %.
MAX_TRIALS = 10_000


@dataclass(frozen=True)
class ColmapPose:
    """COLMAP's cam2_from_cam1, ``x2 = R x1 + T``: R (3, 3), T (3,) unit (None: a rotation
    homography's, homography_pose.py); inliers (N,) bool over
    the matches it was given; camera_models: the COLMAP model of each camera
    ("PINHOLE", "OPENCV", ...; "PINHOLE (undistorted by twoview)" when COLMAP cannot represent
    the calibration)."""

    R: np.ndarray
    T: "np.ndarray | None"
    inliers: np.ndarray
    camera_models: tuple[str, str]


def _camera(cal: Calibration, x_px: np.ndarray, camera_id: int):
    """(COLMAP camera, its points (N, 2) in COLMAP pixels, its model name).  A calibration that
    COLMAP's models cannot hold (skew, thin prism, tilt) is undistorted here and handed over as
    a PINHOLE camera on undistorted pixels."""
    import pycolmap
    from ..colmap import colmap_camera_from_calibration
    try:
        cam = colmap_camera_from_calibration(cal, camera_id)
        return cam, np.ascontiguousarray(x_px + 0.5), cam.model.name
    except InputError:
        K = cal.K
        x_n = cal.undistort(x_px)
        pts = x_n @ K[:2, :2].T + K[:2, 2] + 0.5
        cam = pycolmap.Camera(model="PINHOLE", width=int(cal.width), height=int(cal.height),
                              params=[K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5],
                              camera_id=camera_id)
        return cam, np.ascontiguousarray(pts), "PINHOLE (undistorted by twoview)"


def sampson_px(pose_R: np.ndarray, pose_T: np.ndarray, x1_n: np.ndarray, x2_n: np.ndarray,
               focal_px: float) -> np.ndarray:
    """|Sampson distances| (N,) of calibrated points x1_n, x2_n (N, 2) for (R, T), in pixels."""
    E = skew(pose_T) @ pose_R
    return np.abs(sampson_residuals(homogeneous(x1_n), homogeneous(x2_n), E)) * focal_px


def colmap_relative_pose(matches: Matches, cal1: Calibration, cal2: Calibration,
                         max_error_px: float, seed: int = 0, trim: float = TRIM,
                         rounds: int = 2) -> ColmapPose | None:
    """``pycolmap.estimate_relative_pose`` (LO-RANSAC, tangent Sampson error, threshold
    max_error_px in pixels) over all ``matches`` (full-size pixels of the images cal1, cal2
    describe), then ``pycolmap.refine_relative_pose`` on inliers trimmed ``rounds`` times to
    Sampson distances below ``trim`` robust std (1.4826 x their median; between 0.1 and 1
    times max_error_px): a few matches wrong by about the RANSAC threshold bias a least-squares fit
    far beyond its noise (bench/README.md).  -> ColmapPose, or None when COLMAP finds no pose
    (or fewer than 5 matches)."""
    import pycolmap
    if len(matches.x1_px) < 5:
        return None
    cam1, a, m1 = _camera(cal1, matches.x1_px, 1)
    cam2, b, m2 = _camera(cal2, matches.x2_px, 2)
    opts = pycolmap.RANSACOptions()
    opts.max_error = float(max_error_px)
    opts.random_seed = int(seed)
    opts.num_threads = 1            # one pair per worker: batch parallelises over pairs
    opts.min_num_trials = MIN_TRIALS
    opts.max_num_trials = MAX_TRIALS
    found = pycolmap.estimate_relative_pose(cam1, a, cam2, b, opts)
    if found is None:
        return None
    mask = np.asarray(found["inlier_mask"], bool).reshape(-1)
    pose = found["cam2_from_cam1"]
    x1_n, x2_n = cal1.undistort(matches.x1_px), cal2.undistort(matches.x2_px)
    f = mean_focal_px(cal1, cal2)
    for k in range(rounds + 1):
        if k:
            r = sampson_px(pose.rotation.matrix(), _unit(pose.translation), x1_n, x2_n, f)
            keep = r < np.clip(trim * 1.4826 * np.median(r[mask]), 0.1 * max_error_px, max_error_px)
            if keep.sum() < 6:
                break
            mask = keep
        ref = pycolmap.refine_relative_pose(pose, cam1, a, cam2, b, mask.reshape(-1, 1))
        pose = (ref or {"cam2_from_cam1": pose})["cam2_from_cam1"]
    return ColmapPose(R=np.asarray(pose.rotation.matrix(), float), T=_unit(pose.translation),
                      inliers=mask, camera_models=(m1, m2))


def _unit(t) -> np.ndarray:
    t = np.asarray(t, float)
    return t / np.linalg.norm(t)

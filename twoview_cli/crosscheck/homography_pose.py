"""The cross-check where twoview's motion comes from a homography (a planar scene, a pure
rotation): COLMAP's LO-RANSAC homography over all the check's matches, then on its inliers the
decomposition and transfer-error refinement of twoview's own homography path
(motion/planar.py: Faugeras & Lustman's H = R + T-hat m^T, the plane facing camera 1 most
squarely; motion/pure_rotation.py), and their first-order covariance with the noise sigma of
the inliers' transfer residuals, widened by those residuals' spatial correlation (as
uncertainty.py does for the essential matrix).

Why not COLMAP's relative pose there: on a plane the points do not determine the essential
matrix well, and the 5-point pose and its Sampson covariance go wrong together (rendered
chessboard planes, bench/README.md: the check 0.6-1.0 deg off with a claimed std of 0.1-0.4
deg, so it disagreed with right answers).  COLMAP has no refinement of a homography's pose, so
that step is twoview's; the correspondences and the RANSAC stay COLMAP's and the check's own.

A homography needs no camera model: the matches are undistorted (twoview's model of each
calibration) to pinhole pixels ``K x_n``, and COLMAP's H there is ``K2 H_n K1^-1``.
"""

import numpy as np

from ..calibration import Calibration, mean_focal_px
from ..errors import EstimationError, InputError
from ..motion.homography import project
from ..motion.linalg import homogeneous
from ..motion.from_homography import (motion_from_planar, motion_from_rotation, planar_errors,
                                      rotation_errors)
from ..motion.planar import planar_covariance, planar_motion, transfer_sigma
from ..motion.pure_rotation import rotation_covariance, rotation_motion
from ..noise import scattered_inflation
from .colmap_pose import MAX_TRIALS, MIN_TRIALS, TRIM, ColmapPose
from .matches import Matches
from .uncertainty import GRID_COLUMNS, CheckErrors

#: The check's geometries: what its pose is estimated from.
ESSENTIAL, PLANE, ROTATION = "essential", "plane_homography", "rotation_homography"
#: The check's geometry for each kind of twoview motion (MotionResult.algorithm); others: ESSENTIAL.
GEOMETRY_OF = {"homography-planar": PLANE, "homography-rotation": ROTATION}
PINHOLE = "PINHOLE (undistorted by twoview)"


def _pinhole(x_n: np.ndarray, K: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x_n @ K[:2, :2].T + K[:2, 2])


def _solve(x1_n, x2_n, H, rotation: bool):
    """The homography path's motion on inliers x1_n, x2_n: (its MotionResult, the solver's
    PlanarMotion or RotationMotion, the number of refined parameters)."""
    if rotation:
        rm = rotation_motion(x1_n, x2_n, H)
        return motion_from_rotation(rm), rm, 3
    pm = planar_motion(x1_n, x2_n, H)
    return motion_from_planar(x1_n, x2_n, pm), pm, 8


def homography_check(matches: Matches, cal1: Calibration, cal2: Calibration,
                     max_error_px: float, rotation: bool, seed: int = 0, trim: float = TRIM,
                     rounds: int = 2) -> tuple[ColmapPose, CheckErrors] | tuple[None, None]:
    """COLMAP's homography of ``matches`` (full-size pixels; threshold max_error_px, pinhole
    pixels), its motion (``rotation``: a pure rotation, else a plane) refined on the inliers,
    re-fitted ``rounds`` times on the inliers whose forward transfer distance is below
    ``trim`` robust std (as colmap_pose.colmap_relative_pose trims), and its covariance.
    -> (ColmapPose (T None for a rotation), CheckErrors), or (None, None) when COLMAP finds no
    homography, it is singular, the decomposition puts no plane in front of both cameras, or
    fewer than 6 inliers remain."""
    import pycolmap
    if len(matches.x1_px) < 6:
        return None, None
    x1_n, x2_n = cal1.undistort(matches.x1_px), cal2.undistort(matches.x2_px)
    opts = pycolmap.RANSACOptions()
    opts.max_error = float(max_error_px)
    opts.random_seed = int(seed)
    opts.min_num_trials, opts.max_num_trials = MIN_TRIALS, MAX_TRIALS
    found = pycolmap.estimate_homography_matrix(_pinhole(x1_n, cal1.K), _pinhole(x2_n, cal2.K), opts)
    if found is None:
        return None, None
    mask = np.asarray(found["inlier_mask"], bool).reshape(-1)
    if mask.sum() < 6:
        return None, None
    H = np.linalg.solve(cal2.K, np.asarray(found["H"], float) @ cal1.K)
    f = mean_focal_px(cal1, cal2)
    try:
        for k in range(rounds + 1):
            motion, sol, n_params = _solve(x1_n[mask], x2_n[mask], H, rotation)
            if k == rounds:
                break
            H = sol.R if rotation else sol.H
            fwd = np.linalg.norm(x2_n - project(homogeneous(x1_n), H), axis=1) * f
            keep = fwd < np.clip(trim * 1.4826 * np.median(fwd[mask]), 0.1 * max_error_px, max_error_px)
            if keep.sum() < 6:
                break
            mask = keep
    except (EstimationError, InputError):    # no plane in front of both, or a singular H
        return None, None
    idx, r = np.flatnonzero(mask), sol.residuals
    sigma = transfer_sigma(r, n_params)
    inflation = 0.5 * sum(scattered_inflation(r[:, c], matches.x1_px[idx], cal1.width / GRID_COLUMNS,
                                              (cal1.width, cal1.height)) for c in (0, 1))
    s = sigma * np.sqrt(inflation)
    x1, x2 = x1_n[idx], x2_n[idx]
    cov = (rotation_errors(motion, rotation_covariance(x1, x2, sol, sigma=s)) if rotation
           else planar_errors(motion, planar_covariance(x1, x2, sol, sigma=s)))
    pose = ColmapPose(R=motion.R, T=motion.T, inliers=mask, camera_models=(PINHOLE, PINHOLE))
    return pose, CheckErrors(covariance=cov, sigma_px=sigma * f, correlation_inflation=inflation,
                             n=len(idx))


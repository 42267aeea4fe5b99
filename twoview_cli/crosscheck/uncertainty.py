"""The cross-check's own error estimate: the first-order covariance of COLMAP's refined pose,
computed with twoview's machinery (motion/refined_covariance.py, the Sampson refinement's
sandwich) on COLMAP's SIFT inliers, with the image noise sigma taken from their residuals and
widened by their spatial correlation as twoview's own is (noise.scattered_inflation)."""

from dataclasses import dataclass

import numpy as np

from ..calibration import Calibration, mean_focal_px
from ..motion import MotionResult
from ..motion.covariance import MotionCovariance
from ..motion.linalg import homogeneous, skew
from ..motion.refine import sampson_residuals
from ..motion.refined_covariance import refined_covariance
from ..noise import scattered_inflation
from ..run_options import RunOptions
from .colmap_pose import ColmapPose
from .matches import Matches


#: The reach of the residuals' correlation: twoview's own, noise.py's lags on the default grid.
GRID_COLUMNS = RunOptions.grid[0]


@dataclass(frozen=True)
class CheckErrors:
    """covariance: of COLMAP's (R, T-hat), image noise alone (MotionCovariance conventions);
    sigma_px: the isotropic noise std of the SIFT points from their Sampson residuals, pixels
    (mean focal length); correlation_inflation: the variance factor of those residuals'
    spatial correlation, in the covariance; n: the inliers it is computed from."""

    covariance: MotionCovariance
    sigma_px: float
    correlation_inflation: float
    n: int


def pose_as_result(R: np.ndarray, T: np.ndarray) -> MotionResult:
    """A MotionResult carrying only (R (3, 3), T (3,) unit): what the refined covariance reads."""
    return MotionResult(algorithm="colmap", R=R, T=T, E=skew(T) @ R, translation_vanishes=False,
                        depths=None, points1=None, points2=None, residuals=None,
                        image_error=float("nan"))


def check_errors(pose: ColmapPose, matches: Matches, cal1: Calibration,
                 cal2: Calibration) -> CheckErrors | None:
    """The covariance of ``pose`` from its inliers among ``matches`` (full-size pixels).

    Each camera's points are undistorted (twoview's model of the same calibration COLMAP
    used); r_i (N,) are their Sampson distances at COLMAP's (R, T-hat) in focal units, and
    ``sigma^2 = sum r_i^2 / (N - 5)`` (5 parameters fitted): the refined covariance with that
    isotropic sigma, ``(J^T J)^-1 sigma^2`` to first order, times the residuals' correlation
    inflation over twoview's reach (GRID_COLUMNS).  None with fewer than 6 inliers.
    """
    idx = np.flatnonzero(pose.inliers)
    if len(idx) < 6:
        return None
    x1_n = cal1.undistort(matches.x1_px[idx])
    x2_n = cal2.undistort(matches.x2_px[idx])
    result = pose_as_result(pose.R, pose.T)
    r = sampson_residuals(homogeneous(x1_n), homogeneous(x2_n), result.E)
    sigma = float(np.sqrt(np.sum(r ** 2) / (len(idx) - 5)))
    inflation = scattered_inflation(r, matches.x1_px[idx], cal1.width / GRID_COLUMNS,
                                    (cal1.width, cal1.height))
    cov = refined_covariance(x1_n, x2_n, result, sigma=sigma * np.sqrt(inflation))
    f = mean_focal_px(cal1, cal2)
    return CheckErrors(covariance=cov, sigma_px=sigma * f, correlation_inflation=inflation,
                       n=len(idx))

"""The cross-check as one step: the independent correspondences (matches.py, or matches the
pipeline already has), COLMAP's pose on them (colmap_pose.py; homography_pose.py where
twoview's motion comes from a homography), its own covariance (uncertainty.py) and the
verdict (rule.py)."""

from dataclasses import dataclass

import numpy as np

from ..calibration import Calibration
from ..motion import MotionResult
from ..motion.covariance import DEGENERACY_THRESHOLD, MotionCovariance
from .colmap_pose import ColmapPose, colmap_relative_pose
from .homography_pose import ESSENTIAL, ROTATION, homography_check
from .matches import DEFAULT_FEATURES, DEFAULT_SIDE, Matches, sift_matches
from .rule import CrossCheck, compare
from .uncertainty import CheckErrors, check_errors

#: COLMAP's RANSAC threshold in pixels of the copy the features were extracted at.
THRESHOLD_PX = 1.0
#: The check's own std is multiplied by this before the test: SIFT positions err more than the
#: first-order covariance of their residuals says, even with its correlation inflation
#: (uncertainty.py).  The smallest factor with no false alarm on fountain-P11's 40 pairs at
#: spacings 1-5 (bench/bench_crosscheck.py, bench/README.md): 4 before the correlation
#: inflation, 3 with it, chosen by that rule on those same pairs (3 again on mutual matches:
#: false alarms 7 / 1 / 0 at 1 / 2 / 3).
INFLATION = 3.0
#: Precomputed matches (the guidance's) are used when COLMAP keeps at least this many of them;
#: fewer (wide pairs) and the check extracts its own SIFT at DEFAULT_SIDE (bench/README.md).
MIN_SHARED_INLIERS = 150


@dataclass(frozen=True)
class CheckPose:
    """COLMAP's pose on the matches (None: no pose), its covariance (None without), and the
    record fields that describe it (CrossCheck's tool, correspondences, matches, inliers,
    sigma_px)."""

    pose: ColmapPose | None
    errors: CheckErrors | None
    record: dict


def check_pose(grey1: np.ndarray, grey2: np.ndarray, cal1: Calibration, cal2: Calibration,
               matches: Matches | None = None, side: int | None = DEFAULT_SIDE,
               features: int = DEFAULT_FEATURES, seed: int = 0,
               geometry: str = ESSENTIAL) -> CheckPose:
    """The independent estimate: COLMAP on ``matches`` (precomputed, full-size pixels; None:
    sift_matches at ``side`` px with ``features`` features), RANSAC threshold THRESHOLD_PX
    pixels of the extraction copy, and its covariance.  grey1 (h1, w1), grey2 (h2, w2) uint8: the
    images, full size or reduced (the matches are in the full-size pixels of cal1, cal2).
    geometry: ESSENTIAL (COLMAP's relative pose), PLANE or ROTATION (its homography,
    homography_pose.py)."""
    if matches is None:
        matches = sift_matches(grey1, grey2, side, features,
                               full_shapes=((cal1.height, cal1.width), (cal2.height, cal2.width)))
    threshold = THRESHOLD_PX * max(cal1.width, cal1.height) / max(1, matches.side_px)
    if geometry == ESSENTIAL:
        pose = colmap_relative_pose(matches, cal1, cal2, threshold, seed)
        ce = None if pose is None else check_errors(pose, matches, cal1, cal2)
    else:
        pose, ce = homography_check(matches, cal1, cal2, threshold, geometry == ROTATION, seed)
    record = dict(tool="pycolmap", geometry=geometry, correspondences=matches.describe(),
                  matches=len(matches.x1_px),
                  inliers=0 if pose is None else int(pose.inliers.sum()),
                  sigma_px=None if ce is None else ce.sigma_px,
                  correlation_inflation=None if ce is None else ce.correlation_inflation)
    return CheckPose(pose=pose, errors=ce, record=record)


def verdict(check: CheckPose, motion: MotionResult, errors: MotionCovariance | None,
            compare_translation: bool, inflation: float = INFLATION) -> CrossCheck:
    """rule.compare of twoview's ``motion`` (image-noise covariance ``errors``) against
    ``check``, the check's covariance times inflation**2.  T-hat is compared only where the
    check determines it, its own T-hat std at most covariance.DEGENERACY_THRESHOLD (0.1 rad,
    the general configuration's rule): beyond, a first-order covariance says nothing (a weak
    plane in a rendered room, 50 SIFT inliers: the check's T-hat std 23 deg, and chi2 237 for
    rotations 0.9 deg apart, twoview's 0.06 deg from the truth; bench/README.md)."""
    p, ce = check.pose, check.errors
    t_known = ce is None or bool(ce.covariance.translation_direction_std_deg
                                 <= np.degrees(DEGENERACY_THRESHOLD))
    return compare(motion, errors, None if p is None else p.R, None if p is None else p.T,
                   None if ce is None else ce.covariance, compare_translation and t_known,
                   inflation=float(inflation), **check.record)


def cross_check(grey1: np.ndarray, grey2: np.ndarray, cal1: Calibration, cal2: Calibration,
                motion: MotionResult, errors: MotionCovariance | None, compare_translation: bool,
                matches: Matches | None = None, side: int | None = DEFAULT_SIDE,
                features: int = DEFAULT_FEATURES, seed: int = 0,
                min_shared_inliers: int = MIN_SHARED_INLIERS,
                geometry: str = ESSENTIAL) -> CrossCheck:
    """twoview's ``motion`` against COLMAP's relative pose on correspondences that do not come
    from the flow (check_pose, then verdict).  -> CrossCheck.

    errors: the image noise's share of twoview's covariance (the calibration's share is common
    to both estimates, so it is left out of their difference), None without an error
    estimate; compare_translation: as rule.compare.  matches: precomputed Matches (full-size
    pixels), used when COLMAP keeps at least min_shared_inliers of them; else (or None) SIFT
    at ``side`` px with ``features`` features.  geometry: as check_pose (PLANE or ROTATION
    where twoview's motion comes from a homography).
    """
    check = None
    if matches is not None:
        check = check_pose(grey1, grey2, cal1, cal2, matches, seed=seed, geometry=geometry)
        if check.record["inliers"] < min_shared_inliers:
            check = None
    if check is None:
        check = check_pose(grey1, grey2, cal1, cal2, None, side, features, seed, geometry)
    return verdict(check, motion, errors, compare_translation)

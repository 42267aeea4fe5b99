"""The independent cross-check: pycolmap's relative pose on the same correspondences, and the
rule that decides whether it disagrees with ours."""

from dataclasses import asdict, dataclass

import numpy as np

from .calibration import Calibration
from .metrics import rotation_error_deg, translation_error_deg
from .motion import MotionResult
from .motion.covariance import MotionCovariance

#: Without an error estimate, a difference above this many degrees disagrees.
NO_ESTIMATE_LIMIT_DEG = 1.0
#: With one, a difference above this many estimated std (floored at 1e-3 degrees) disagrees.
N_STD = 3


@dataclass(frozen=True)
class CrossCheck:
    """pycolmap against twoview: differences in degrees (None where COLMAP found no pose, or for
    T when ours vanishes), COLMAP's inlier count, the limits applied and the verdict."""

    tool: str
    rotation_diff_deg: float | None
    translation_diff_deg: float | None
    inliers: int
    rotation_limit_deg: float | None
    translation_limit_deg: float | None
    limit_basis: str
    disagrees: bool

    def warning(self) -> str:
        """The one line that says what disagreed, in the terms of what was compared."""
        if self.rotation_diff_deg is None:
            return "pycolmap found no relative pose on these correspondences"
        t = "n/a" if self.translation_diff_deg is None else f"{self.translation_diff_deg:.3f} deg"
        return (f"pycolmap disagrees with twoview by more than {self.limit_basis}: "
                f"rotation {self.rotation_diff_deg:.3f} deg, translation {t}")

    def to_dict(self) -> dict:
        return asdict(self)


def compare_with_colmap(motion: MotionResult, errors: MotionCovariance | None, x1_n: np.ndarray,
                        x2_n: np.ndarray, cal1: Calibration, cal2: Calibration,
                        threshold_px: float, compare_translation: bool = True) -> CrossCheck:
    """pycolmap's relative pose on x1_n, x2_n (N, 2) against ``motion``: it disagrees when a
    difference exceeds N_STD estimated std, or NO_ESTIMATE_LIMIT_DEG without an error estimate.
    compare_translation: False where COLMAP's essential-matrix T-hat means nothing (a planar
    scene, a pure rotation): R alone is compared."""
    from .colmap import colmap_relative_pose
    if errors is not None:
        basis = f"{N_STD} estimated std"
        lim_r = N_STD * max(errors.rotation_std_deg, 1e-3)
        lim_t = N_STD * max(errors.translation_direction_std_deg, 1e-3)
    else:
        basis = f"{NO_ESTIMATE_LIMIT_DEG:g} degree, the limit without an error estimate"
        lim_r = lim_t = NO_ESTIMATE_LIMIT_DEG
    got = colmap_relative_pose(x1_n, x2_n, cal1.K, (cal1.width, cal1.height), cal2.K,
                               (cal2.width, cal2.height), threshold_px)
    if got is None:
        return CrossCheck(tool="pycolmap", rotation_diff_deg=None, translation_diff_deg=None,
                          inliers=0, rotation_limit_deg=lim_r, translation_limit_deg=lim_t,
                          limit_basis=basis, disagrees=True)
    R, t, n_in = got
    dr = rotation_error_deg(motion.R, R)
    dt = translation_error_deg(motion.T, t) if motion.T is not None and compare_translation else None
    return CrossCheck(tool="pycolmap", rotation_diff_deg=dr, translation_diff_deg=dt, inliers=n_in,
                      rotation_limit_deg=lim_r, translation_limit_deg=lim_t, limit_basis=basis,
                      disagrees=bool(dr > lim_r or (dt is not None and dt > lim_t)))

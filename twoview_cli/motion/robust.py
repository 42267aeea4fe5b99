"""Robust Sampson refinement: the Cauchy loss by iteratively reweighted least squares.

Inside the 1 px MAGSAC threshold a few correspondences still fit worse than the noise allows
(flow errors at occlusions and repeated texture).  Squared Sampson distances give them their
full pull; the Cauchy loss ``rho(r) = (c s)^2 / 2 log(1 + (r / (c s))^2)`` bounds it.  Each
round fixes the weights ``w_i = 1 / (1 + (r_i / (c s))^2)`` (rho'(r) / r) at the current motion,
s = 1.4826 median |r_i| (the residuals' robust std), and runs refine.refine_rt with them;
the start is refine.refine_global's unweighted optimum.  The first-order covariance of the
result is refine.refined_covariance with the final weights held fixed (sandwich).
"""

import numpy as np

from .linalg import check_correspondences, homogeneous, skew
from .refine import refine_global, refine_rt, sampson_residuals
from .result import MotionResult
from .weng1989 import structure_from_motion

#: Cauchy scale in units of the residuals' robust std (1.4826 MAD); rounds of reweighting.
#: bench/README.md (issue 12): c = 1.5-3 and 3 or 6 rounds measured on fountain-P11.
CAUCHY_C, ROUNDS = 2.0, 6


def cauchy_weights(r: np.ndarray, c: float = CAUCHY_C) -> np.ndarray:
    """IRLS weights (N,) of the Cauchy loss for residuals r (N,), scale c times
    1.4826 median |r|; all 1 when that scale is 0 (an exact fit)."""
    scale = c * 1.4826 * float(np.median(np.abs(r)))
    if not scale > 0:
        return np.ones(len(r))
    return 1.0 / (1.0 + (r / scale) ** 2)


def robust_weights(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
                   c: float = CAUCHY_C) -> np.ndarray:
    """cauchy_weights (N,) of the Sampson distances of (N, 2) calibrated points at a motion
    with T-hat: the weights the refinement's last round converged to."""
    X1, X2 = homogeneous(np.asarray(x1_n, float)), homogeneous(np.asarray(x2_n, float))
    return cauchy_weights(sampson_residuals(X1, X2, skew(result.T) @ result.R), c)


def refine_motion_robust(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
                         alpha: float = 1e-9, c: float = CAUCHY_C, rounds: int = ROUNDS,
                         max_iter: int = 50, global_start: bool = True) -> MotionResult:
    """Refine a motion by the Cauchy loss on the Sampson distances (module docstring).
    -> MotionResult (algorithm "weng+cauchy"), as refine.refine_motion; a result without
    T-hat is returned unchanged.  x1_n, x2_n (N, 2) calibrated coordinates.  global_start
    False: the unweighted start is refine_rt from the result alone (no pencil starts)."""
    if result.T is None:
        return result
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    if global_start:
        R, T, _ = refine_global(X1, X2, result.R, result.T, max_iter)
    else:
        R, T, _, _ = refine_rt(X1, X2, result.R, result.T, max_iter)
    for _ in range(rounds):
        w = cauchy_weights(sampson_residuals(X1, X2, skew(T) @ R), c)
        R, T, _, _ = refine_rt(X1, X2, R, T, max_iter, weights=w)
    return structure_from_motion("weng+cauchy", x1, x2, X1, X2, skew(T) @ R, R, T, alpha,
                                 sign_rule=False)

"""Does the pair agree with the calibration's focal length?  A wrong focal length (a wrong
calibration file, a zoomed lens) bends every ray, the essential matrix absorbs most of it, and
the motion comes out wrong by degrees with error bars of hundredths (bench/README.md: the
bundled pair with f x 0.7, 3.4 deg against 0.07 deg), while every other signal stays quiet.

The test: scale both focal lengths by s (the principal point and the distortion fixed: the
undistorted coordinates are divided by s), refit (R, T) to the Sampson distances at each s
(motion/refine.refine_rt), and find the s that fits best.  With C(s) the sum of squared
Sampson distances in pixels, n points and the 5 + 1 parameters, the likelihood ratio

    z^2 = (C(1) - C(s_min)) / (C(s_min) / (n - 6)) / inflation

is chi-square with 1 dof when the calibration is right (the residuals' spatial correlation
widens the noise variance by ``inflation``, noise.py).  sd = |s_min - 1| / z is the std of s
it implies; where the calibration states the focal's own std (c, relative), the test is
``|s_min - 1| / hypot(sd, c)``.  The inflation is that of the residuals at s_min.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .motion.linalg import homogeneous, skew
from .motion.refine import refine_rt, sampson_residuals

#: The focal scales searched (log-uniform by golden sections), and the search's precision.
SCALE_RANGE = (0.5, 2.0)
SCALE_TOL = 1e-3
#: C is first taken at 1 and 1 +- STEP; where the parabola through them has its minimum
#: within NEAR of 1 it replaces the search (~17 refits); a last parabola round the minimum
#: (relative step FINE_STEP, at most NEWTON_STEPS of them) gives s (7-13 refits near 1).
STEP, NEAR, FINE_STEP, NEWTON_STEPS = 0.01, 0.03, 1e-4, 3


@dataclass(frozen=True)
class FocalEvidence:
    """scale: the focal scale the pair fits best (1 = the calibration's); z: how many of its
    std it lies from 1 (module docstring); focal_px: the calibration's mean focal length."""

    scale: float
    z: float
    focal_px: float


def _cost(x1_n, x2_n, s, R, T, focal_px):
    """(C(s) in px^2, R, T, the Sampson residuals (n,) px) with (R, T) refitted from the given
    ones."""
    X1, X2 = homogeneous(x1_n / s), homogeneous(x2_n / s)
    R, T, _, _ = refine_rt(X1, X2, R, T)
    r = sampson_residuals(X1, X2, skew(T) @ R) * (s * focal_px)
    return float(r @ r), R, T, r


def focal_evidence(x1_n: np.ndarray, x2_n: np.ndarray, R: np.ndarray, T: np.ndarray,
                   focal_px: float, inflation_of: Callable[[np.ndarray], float],
                   focal_rel_std: float = 0.0) -> FocalEvidence | None:
    """The test of the module docstring on the used samples' undistorted coordinates x1_n,
    x2_n (n, 2) and their refined motion (R, T unit); focal_px: the mean focal length in
    pixels; inflation_of(residuals (n,)): the correlation inflation of residuals at the
    samples (noise.sample_inflation), taken at the best scale: under a wrong focal length the
    misfit is itself spatially correlated (inflation 17-27 on the bundled pair with f x 0.8-1.3,
    2.4 with its own); focal_rel_std: the calibration's own relative std of f (0: unknown).
    None with fewer than 20 points."""
    n = len(x1_n)
    if n < 20 or T is None:
        return None
    c1, _, _, r1 = _cost(x1_n, x2_n, 1.0, R, T, focal_px)
    s = _parabola(x1_n, x2_n, 1.0, c1, STEP, R, T, focal_px)
    if abs(s - 1.0) >= NEAR:                       # the parabola through 1 +- STEP is far off
        s = _search(x1_n, x2_n, R, T, focal_px)
    for _ in range(NEWTON_STEPS):                  # secant Newton steps, FINE_STEP apart
        c, R, T, _ = _cost(x1_n, x2_n, s, R, T, focal_px)
        s, last = _parabola(x1_n, x2_n, s, c, FINE_STEP * s, R, T, focal_px), s
        if not math.isfinite(s) or abs(s - last) < 1e-10:
            break
    s = s if math.isfinite(s) else last
    cmin, _, _, rmin = _cost(x1_n, x2_n, s, R, T, focal_px)
    if not cmin < c1:
        s, cmin, rmin = 1.0, c1, r1
    inflation = max(1.0, inflation_of(rmin))
    cmin = max(cmin, np.finfo(float).tiny * n)     # noise-free: z huge, still finite
    z = math.sqrt(max((c1 - cmin) / (cmin / max(n - 6, 1)) / inflation, 0.0))
    if focal_rel_std > 0 and z > 0:
        z = abs(s - 1) / math.hypot(abs(s - 1) / z, focal_rel_std)
    return FocalEvidence(scale=float(s), z=float(z), focal_px=float(focal_px))


def _parabola(x1_n, x2_n, s0, c0, h, R, T, focal_px) -> float:
    """The s at the minimum of the parabola through C(s0 - h), C(s0) = c0, C(s0 + h) (a secant
    Newton step; inf where it has none)."""
    cp = _cost(x1_n, x2_n, s0 + h, R, T, focal_px)[0]
    cm = _cost(x1_n, x2_n, s0 - h, R, T, focal_px)[0]
    curv, slope = (cp - 2 * c0 + cm) / h ** 2, (cp - cm) / (2 * h)
    return s0 - slope / curv if curv > 0 else math.inf


def _search(x1_n, x2_n, R, T, focal_px) -> float:
    """The best focal scale in SCALE_RANGE: golden sections on log s, each refit warm-started
    from the last."""
    lo, hi = (math.log(v) for v in SCALE_RANGE)
    g = (math.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    A = _cost(x1_n, x2_n, math.exp(a), R, T, focal_px)
    B = _cost(x1_n, x2_n, math.exp(b), R, T, focal_px)
    while hi - lo > SCALE_TOL:
        if A[0] < B[0]:
            hi, b, B = b, a, A
            a = hi - g * (hi - lo)
            A = _cost(x1_n, x2_n, math.exp(a), A[1], A[2], focal_px)
        else:
            lo, a, A = a, b, B
            b = lo + g * (hi - lo)
            B = _cost(x1_n, x2_n, math.exp(b), B[1], B[2], focal_px)
    return math.exp(a if A[0] < B[0] else b)

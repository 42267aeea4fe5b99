"""The image-noise model behind the error estimates: one sigma per pair from the residuals,
widened by the measured spatial correlation of the residuals over the sample grid.

Why the widening: the first-order covariances (Sec. III and the Sampson refinement) assume
independent errors per sample.  Dense flow errors are correlated over a few patches; at the
default spacing the signed Sampson residuals of neighbouring samples on fountain-P11 correlate
by 0.1-0.2 (bench/bench_flow_errors.py measures 0.06 on synthetic warps).  For a statistic that
sums smooth functions of the samples, correlation rho_d at grid lag d = (dx, dy) multiplies the
variance by ``sum_d rho_d`` over the 2-D lags (the effective number of independent samples is n
over that factor; the diagonal lags count as much as the axes); the residuals of the pair
itself give rho, so no ground truth is needed.  The general path uses its Sampson residuals,
the planar and pure-rotation paths their homography's transfer residuals.
Samples that are not one per grid cell (spread samples, SIFT tracks) get the same sum over
the pairs within the grid's reach (scattered_inflation), not a factor of 1.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .blocks import BlockCheck
from .calibration import Calibration
from .errors import EstimationError
from .motion import MotionResult
from .motion.linalg import homogeneous, skew
from .motion.refine import sampson_residuals

#: Lags (grid cells) over which the residual correlation is summed.
LAGS = (1, 2, 3)


@dataclass(frozen=True)
class NoiseModel:
    """The image noise the error estimates assume.

    sigma_px: std of one image coordinate (pixels); source: where it came from; inflation: the
    variance factor for the residuals' spatial correlation (1 = independent); cov1_n, cov2_n
    (2, 2), or (N, 2, 2) per point: ``inflation * sigma^2`` (times each point's shape) in
    calibrated units of each image; kind: "isotropic" or "structure" (per-point shapes);
    check: the spatial-block check of the error bars it gave (blocks.py), None before the fit
    or with too few samples; its widening multiplies the noise share of the covariances
    (cov1_n, cov2_n stay the model's).
    """

    sigma_px: float
    source: str
    inflation: float
    cov1_n: np.ndarray
    cov2_n: np.ndarray
    kind: str = "isotropic"
    check: BlockCheck | None = None


def estimate_sigma_px(motion: MotionResult, f1: float, f2: float) -> float:
    """Noise std in pixels from the residuals of the fitted motion.

    Each point gives 4 coordinates and costs 3 (its 3-D position); the motion costs 5: the
    residual sum ``sum(d_i^2 + d'_i^2)`` has n - 5 degrees of freedom.  Residuals are converted
    from focal units with the mean focal length of each image (f1, f2).
    """
    d = motion.residuals
    ss = np.sum((d[:, 0] * f1) ** 2 + (d[:, 1] * f2) ** 2)
    return float(np.sqrt(ss / max(len(d) - 5, 1)))


def _lags() -> list[tuple[int, int]]:
    """The half plane of grid lags (dx, dy) within LAGS: (1..L, 0) and (-L..L, 1..L)."""
    L = max(LAGS)
    return [(dx, 0) for dx in range(1, L + 1)] + [(dx, dy) for dy in range(1, L + 1)
                                                  for dx in range(-L, L + 1)]


def _lag_correlation(g: np.ndarray, dx: int, dy: int) -> float:
    """Correlation of the grid g (gy, gx) (NaN: no sample) with itself shifted by (dx, dy)."""
    a = g[:g.shape[0] - dy, max(0, -dx):g.shape[1] - max(0, dx)]
    b = g[dy:, max(0, dx):g.shape[1] - max(0, -dx)]
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() <= 10:
        return 0.0
    u, v = a[ok] - np.mean(a[ok]), b[ok] - np.mean(b[ok])
    return float(u @ v / np.sqrt((u @ u) * (v @ v))) if u @ u > 0 and v @ v > 0 else 0.0


def correlation_inflation(residuals: np.ndarray, used: np.ndarray, grid: tuple[int, int]) -> float:
    """Variance factor ``sum_d rho_d = 1 + 2 sum_{d in a half plane} rho_d`` (at least 1) over
    the 2-D grid lags d = (dx, dy), |dx|, |dy| <= max(LAGS), of signed residuals (M,) of the
    used samples; used (gx * gy,) bool marks them among the grid's samples (cell order: row by
    row).  The diagonal lags count: a field correlated over a k x k patch widens a sum's
    variance by about k^2, not 2k - 1 (Monte Carlo in tests/test_homography_noise.py)."""
    gx, gy = grid
    if used.size != gx * gy:
        return 1.0
    g = np.full(gx * gy, np.nan)
    g[np.flatnonzero(used)] = residuals
    g = g.reshape(gy, gx)
    total = sum(_lag_correlation(g, dx, dy) for dx, dy in _lags())
    return max(1.0, 1.0 + 2.0 * total)


def on_grid(points_px: np.ndarray, used: np.ndarray, grid: tuple[int, int],
            size: tuple[int, int]) -> bool:
    """Are the used samples one per grid cell, row by row?  used (N,) bool over all samples,
    points_px (M, 2) the used ones' positions in an image of size (width, height): N must be
    gx * gy and the sample of index i = row * gx + col must lie in cell (col, row)."""
    gx, gy = grid
    if used.size != gx * gy:
        return False
    i = np.flatnonzero(used)
    p = np.asarray(points_px, float)
    col = np.floor(p[:, 0] / (size[0] / gx))
    row = np.floor(p[:, 1] / (size[1] / gy))
    return bool(len(i) == len(p) and np.all(col == i % gx) and np.all(row == i // gx))


def sample_inflation(residuals: np.ndarray, used: np.ndarray, grid: tuple[int, int],
                     points_px: np.ndarray, size: tuple[int, int]) -> float:
    """The residuals' correlation inflation for the used samples at points_px (M, 2) of an
    image of size (width, height): over the grid's lags (correlation_inflation) when the
    samples are one per cell (on_grid), else over the pairs within the same reach
    (scattered_inflation, the grid's spacing ``width / gx``)."""
    if on_grid(points_px, used, grid, size):
        return correlation_inflation(residuals, used, grid)
    return scattered_inflation(residuals, points_px, size[0] / grid[0], size)


def scattered_inflation(residuals: np.ndarray, points_px: np.ndarray, spacing_px: float,
                        size: tuple[int, int]) -> float:
    """The same variance factor for samples anywhere in an image of size (width, height)
    (spread samples, SIFT tracks: not one per grid cell): ``1 + 2 sum_{i<j} c_ij u_i u_j /
    sum u_i^2`` over the pairs closer than the grid's lags, ``|dx|, |dy| <= r = (max(LAGS) +
    1/2) * spacing_px``, of the centred residuals u (M,) at points_px (M, 2).  Without c_ij
    that is Var(sum u) / (M var u) with far pairs uncorrelated; c_ij = (1/a_i + 1/a_j) / 2,
    a_i the share of sample i's window (2r x 2r) inside the image, makes up for the
    neighbours a sample at the edge cannot have, as the grid's per-lag correlations do (on a
    full grid it is within a few per cent of correlation_inflation).  O(M k) for k samples
    within a window: a sweep over the samples sorted by x, never an M x M matrix."""
    u = np.asarray(residuals, float) - np.mean(residuals)
    pts = np.asarray(points_px, float)
    order = np.argsort(pts[:, 0], kind="stable")
    x, y, u = pts[order, 0], pts[order, 1], u[order]
    r = (max(LAGS) + 0.5) * spacing_px

    def inside(c, n):
        return (np.minimum(c + r, n) - np.maximum(c - r, 0)) / (2 * r)
    inv_a = 1.0 / (inside(x, size[0]) * inside(y, size[1]))
    end = np.searchsorted(x, x + r, side="right")            # first sample out of reach in x
    total, idx = 0.0, np.arange(len(u))
    for k in range(1, int((end - idx).max(initial=1))):
        i = idx[: len(u) - k]
        i = i[(i + k < end[i]) & (np.abs(y[i + k] - y[i]) <= r)]
        total += float(np.sum(u[i] * u[i + k] * (inv_a[i] + inv_a[i + k]))) / 2
    uu = float(u @ u)
    return max(1.0, 1.0 + 2.0 * total / uu) if uu > 0 else 1.0


def transfer_inflation(residuals: np.ndarray, used: np.ndarray, grid: tuple[int, int],
                       points_px: np.ndarray, size: tuple[int, int]) -> float:
    """sample_inflation of a homography's transfer residuals (M, 4) (homography.py): the
    mean of those of the forward residual's two components (the backward one is, to first
    order, the forward one mapped back, so it adds no new correlation)."""
    r = np.asarray(residuals, float)
    return 0.5 * (sample_inflation(r[:, 0], used, grid, points_px, size)
                  + sample_inflation(r[:, 1], used, grid, points_px, size))


def residual_sigma(motion: MotionResult, cal1: Calibration, cal2: Calibration) -> tuple[float, str]:
    """sigma (pixels) from the reprojection residuals of a motion with T, and its description."""
    if motion.residuals is None:
        raise EstimationError("the translation vanishes, so sigma cannot be estimated from "
                              "residuals; give --sigma PIXELS")
    return (estimate_sigma_px(motion, np.mean(cal1.focal_px), np.mean(cal2.focal_px)),
            "auto: reprojection residuals of the corrected points, n - 5 degrees of freedom")


def sampson_inflation(motion: MotionResult, x1_n: np.ndarray, x2_n: np.ndarray,
                      used: np.ndarray, grid: tuple[int, int], points_px: np.ndarray,
                      size: tuple[int, int]) -> float:
    """sample_inflation of the motion's signed Sampson residuals (1 without T)."""
    if motion.T is None:
        return 1.0
    r = sampson_residuals(homogeneous(x1_n), homogeneous(x2_n), skew(motion.T) @ motion.R)
    return sample_inflation(r, used, grid, points_px, size)


def noise_model(sigma: float | str, auto: Callable[[], tuple[float, str]], inflation: float,
                cal1: Calibration, cal2: Calibration) -> NoiseModel:
    """The given sigma (pixels), or for "auto" the residual-based ``auto()`` = (sigma_px,
    description); the variance widened by ``inflation`` (correlation_inflation)."""
    sigma_px, source = auto() if sigma == "auto" else (float(sigma), "given")
    (fx1, fy1), (fx2, fy2) = cal1.focal_px, cal2.focal_px
    v = inflation * sigma_px ** 2
    return NoiseModel(sigma_px=sigma_px, source=source, inflation=inflation,
                      cov1_n=np.diag([v / fx1 ** 2, v / fy1 ** 2]),
                      cov2_n=np.diag([v / fx2 ** 2, v / fy2 ** 2]))


def calibrated_shapes(cov_px: np.ndarray, cal: Calibration) -> np.ndarray:
    """Unit-sigma pixel covariance shapes (N, 2, 2) in calibrated units, ``D C D`` with
    D = diag(1/fx, 1/fy) (the undistortion's own Jacobian is left out: it differs from D by the
    distortion, a few per cent at the corners for usual lenses)."""
    d = np.array([1.0 / cal.focal_px[0], 1.0 / cal.focal_px[1]])
    return cov_px * d[None, :, None] * d[None, None, :]


def _structure_model(sigma_px: float, source: str, inflation: float, c1: np.ndarray,
                     c2: np.ndarray) -> NoiseModel:
    v = inflation * sigma_px ** 2
    return NoiseModel(sigma_px=sigma_px, source=source, inflation=inflation, cov1_n=v * c1,
                      cov2_n=v * c2, kind="structure")


def sampson_variances(R: np.ndarray, T: np.ndarray, x1_n: np.ndarray, x2_n: np.ndarray,
                      c1: np.ndarray, c2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(r^2 (N,), s (N,)): the squared Sampson residuals of E = [T]x R and the unit-sigma
    variances s_i = g_i blockdiag(c1_i, c2_i) g_i^T that the calibrated shapes c1, c2
    (N, 2, 2) give them.  x1_n, x2_n (N, 2) undistorted."""
    from .motion.refine import coordinate_gradients
    from .motion.refined_covariance import point_variances
    X1, X2 = homogeneous(x1_n), homogeneous(x2_n)
    E = skew(T) @ R
    return (sampson_residuals(X1, X2, E) ** 2,
            point_variances(coordinate_gradients(X1, X2, E), c1, c2))


def structure_noise(motion: MotionResult, x1_n: np.ndarray, x2_n: np.ndarray,
                    cov1_px: np.ndarray, cov2_px: np.ndarray, cal1: Calibration,
                    cal2: Calibration, sigma: float | str, inflation: float) -> NoiseModel:
    """Per-point noise: sigma^2 times each correspondence's structure-tensor shape
    (correspondences.noise; unit median), one sigma per pair.  For "auto", sigma^2 is the
    weighted fit of the Sampson residuals r_i to their predicted variances s_i
    (sampson_variances): ``sigma^2 = sum r_i^2 / sum s_i * n / (n - 5)`` (5 motion
    parameters).  x1_n, x2_n (M, 2) and the shapes (M, 2, 2): the used samples."""
    c1, c2 = calibrated_shapes(cov1_px, cal1), calibrated_shapes(cov2_px, cal2)
    if sigma != "auto":
        return _structure_model(float(sigma), "given", inflation, c1, c2)
    if motion.T is None:
        raise EstimationError("the translation vanishes, so sigma cannot be estimated from "
                              "residuals; give --sigma PIXELS")
    r2, s = sampson_variances(motion.R, motion.T, x1_n, x2_n, c1, c2)
    n = len(r2)
    sigma_px = float(np.sqrt(np.sum(r2) / np.sum(s) * n / max(n - 5, 1)))
    return _structure_model(sigma_px, "auto: Sampson residuals against their structure-tensor "
                            "variances, n - 5 degrees of freedom", inflation, c1, c2)


def transfer_structure_noise(x1_n: np.ndarray, x2_n: np.ndarray, H: np.ndarray,
                             cov1_px: np.ndarray, cov2_px: np.ndarray, cal1: Calibration,
                             cal2: Calibration, sigma: float | str, inflation: float,
                             n_params: int) -> NoiseModel:
    """structure_noise for a homography fit (planar scene, pure rotation): for "auto", sigma^2
    fits the symmetric transfer residuals r_i (4,) of ``X2 ~ H X1`` to their predicted
    variances, ``sigma^2 = sum |r_i|^2 / sum tr(G_i S_i G_i^T) * 2n / (2n - P)`` with G_i the
    residuals' coordinate gradients, S_i the unit shapes (homography.residual_covariances) and
    P = n_params (each point's 4 residuals span its 2 constraints, 2n in all).
    x1_n, x2_n (M, 2), H (3, 3) and the shapes (M, 2, 2): the homography's inliers."""
    from .motion.homography import coordinate_gradients, residual_covariances, transfer_residuals
    c1, c2 = calibrated_shapes(cov1_px, cal1), calibrated_shapes(cov2_px, cal2)
    if sigma != "auto":
        return _structure_model(float(sigma), "given", inflation, c1, c2)
    X1, X2 = homogeneous(x1_n), homogeneous(x2_n)
    r = transfer_residuals(X1, X2, H)
    s = np.trace(residual_covariances(coordinate_gradients(X1, X2, H), c1, c2), axis1=1, axis2=2)
    n = len(r)
    sigma_px = float(np.sqrt(np.sum(r ** 2) / np.sum(s) * 2 * n / max(2 * n - n_params, 1)))
    return _structure_model(sigma_px, "auto: transfer residuals of the homography against their "
                            "structure-tensor variances, 2n - P degrees of freedom", inflation, c1, c2)

"""Per-point noise of a correspondence from its local structure tensor.

For a translational match over a window W with image noise of std sigma_I (grey levels), the
least-squares displacement has covariance sigma_I^2 G^-1, G = sum_W grad I grad I^T (the
Lucas-Kanade normal equations; Förstner 1987).  The unit-sigma shapes returned here are G^-1
normalised by one factor per pair, so that cov_px = sigma_px^2 * shape with sigma_px the
pair's pixel std estimated from the residuals."""

import numpy as np

def structure_tensors(grey: np.ndarray, pts: np.ndarray, win: int = 21) -> np.ndarray:
    """G (N, 2, 2) = sum over a win x win window centred on each point (N, 2) of the outer
    product of central-difference gradients (grey levels per pixel).  Central differences,
    not the Scharr derivatives LK iterates with: at convergence a match responds to a shift
    through the bilinearly interpolated image, whose slope is the unsmoothed difference; with
    Scharr gradients sigma^2 G^-1 over-predicted LK's spread by 10-20 %, with central
    differences it matches within 3 % (Monte Carlo, tests/test_correspondences_noise.py).
    Bilinear samples at sub-pixel centres; points outside replicate the border."""
    import cv2
    n = len(pts)
    if n == 0:
        return np.zeros((0, 2, 2))
    r = win // 2 + 1                    # one extra ring for the differences
    o = np.arange(-r, r + 1, dtype=np.float32)
    mx = (pts[:, 0, None, None].astype(np.float32) + o[None, None, :]).repeat(len(o), 1)
    my = (pts[:, 1, None, None].astype(np.float32) + o[None, :, None]).repeat(len(o), 2)
    src = grey.astype(np.float32)
    m = len(o)
    step = max(1, 32000 // m)                # cv2.remap keeps maps under SHRT_MAX rows
    P = np.concatenate([cv2.remap(src, mx[i:i + step].reshape(-1, m),
                                  my[i:i + step].reshape(-1, m), cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REPLICATE)
                        for i in range(0, n, step)]).reshape(n, m, m)
    dx = P[:, :, 2:] - P[:, :, :-2]                                    # (n, m, m-2)
    dy = P[:, 2:, :] - P[:, :-2, :]                                    # (n, m-2, m)
    gx, gy = 0.5 * dx[:, 1:-1, :], 0.5 * dy[:, :, 1:-1]
    gx, gy = gx.reshape(n, -1).astype(np.float64), gy.reshape(n, -1).astype(np.float64)
    G = np.empty((n, 2, 2))
    G[:, 0, 0] = np.einsum("ij,ij->i", gx, gx)
    G[:, 1, 1] = np.einsum("ij,ij->i", gy, gy)
    G[:, 0, 1] = G[:, 1, 0] = np.einsum("ij,ij->i", gx, gy)
    return G


def inverse_2x2(G: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """(N, 2, 2) inverses of symmetric (N, 2, 2) matrices, G + ridge I (ridge keeps a flat
    patch's covariance finite but large)."""
    a, b, d = G[:, 0, 0] + ridge, G[:, 0, 1], G[:, 1, 1] + ridge
    det = a * d - b * b
    out = np.empty_like(G)
    out[:, 0, 0], out[:, 1, 1] = d / det, a / det
    out[:, 0, 1] = out[:, 1, 0] = -b / det
    return out


def covariance_shapes(grey1: np.ndarray, x1_px: np.ndarray, grey2: np.ndarray,
                      x2_px: np.ndarray, keep: np.ndarray, win: int = 21,
                      scale1: tuple = (1.0, 1.0), scale2: tuple = (1.0, 1.0)
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sigma covariance shapes (cov1, cov2), each (N, 2, 2), in each image's own pixels.

    grey1, grey2 may be reduced copies of the images, x1_px, x2_px (N, 2) points in them, and
    scale1, scale2 (sx, sy) the reduced / full pixel ratios: the shapes are returned in
    full-size pixels (G^-1 of the reduced image times 1 / (s_i s_j)).

    cov_i = G_i^-1 / c with G_i the structure tensor at x_i in image i and one factor c per
    pair: the median over kept points of (tr G1^-1 + tr G2^-1) / 4, so that a typical shape has
    unit variance per axis and sigma_px keeps its meaning of a typical pixel std.  A ridge of
    1e-3 of the median tr G keeps textureless points finite (and heavily down-weighted).
    NaN points (undefined x2) get NaN shapes.
    """
    G1 = structure_tensors(grey1, np.nan_to_num(x1_px), win)
    G2 = structure_tensors(grey2, np.nan_to_num(x2_px), win)
    sel = keep if keep.any() else np.ones(len(keep), bool)
    ridge = 1e-3 * np.median(np.concatenate([np.trace(G1[sel], axis1=1, axis2=2),
                                             np.trace(G2[sel], axis1=1, axis2=2)])) + 1e-12
    C1, C2 = inverse_2x2(G1, ridge), inverse_2x2(G2, ridge)
    C1 = C1 / np.outer(scale1, scale1)
    C2 = C2 / np.outer(scale2, scale2)
    c = np.median(np.trace(C1[sel], axis1=1, axis2=2) + np.trace(C2[sel], axis1=1, axis2=2)) / 4
    bad = ~np.isfinite(x2_px).all(1)
    C1[bad] = np.nan
    C2[bad] = np.nan
    return C1 / c, C2 / c

"""The error bars checked against the samples' own scatter: the cluster-robust sandwich over
spatial blocks of the image.

The first-order covariances (Section III, the Sampson refinement, the homography fits) take
the noise model on trust: independent samples with the structure tensor's shapes, sigma from
the residuals, widened by their correlation at short lags (noise.py).  Errors correlated over
a larger part of the image (a face the flow follows with a bias, a region it half follows)
are outside that model and leave the error bars too small.  The cluster-robust sandwich
(Liang & Zeger 1986; to first order the delete-a-block jackknife) needs no noise model.  A
least-squares fit's optimum solves ``sum_i J_i^T r_i = 0``, so to first order ``p - p_true =
-H^-1 sum_i J_i^T e_i`` (H = sum_i J_i^T J_i, e the noise's part of the residuals), and with the
samples in B spatial blocks, independent of one another but correlated in any way inside,

    C_B = H^-1 (sum_b s_b s_b^T) H^-1,     s_b = sum_{i in b} J_i^T r_i,

measures Cov(p) from the residuals alone.  It is compared with its own expectation under the
noise model (S_i: the model's covariance of sample i's residuals), exact to first order since
the residuals are the noise less what the fit absorbed, ``r = (I - J H^-1 J^T) e``:

    E[s_b s_c^T] = [b = c] M_b - H_b H^-1 M_c - M_b H^-1 H_c + H_b H^-1 M H^-1 H_c,

with H_b, M_b the block's sums of J_i^T J_i and J_i^T S_i J_i (M = sum_b M_b).  For the
rotation and the translation direction, q = the trace of that block of C_B is a quadratic
form in the Gaussian scores: its ratio to its expectation is 1 under the model, with the
variance 2 tr((K Sigma)^2) / tr(K Sigma)^2 (Sigma the scores' joint covariance above), whence
nu effective degrees of freedom (Satterthwaite) and the limit chi^2_nu's 0.99 quantile over
nu (Wilson & Hilferty).  Where a ratio exceeds its limit the model is refused and the noise
share is widened by the larger ratio: a scalar misscaling of the noise is then corrected
exactly, and errors shared within blocks are counted.  Below the limits nothing changes.
The blocks are equal-count cells of recursive median splits of the samples' image-1
positions (x, then y, ...), so an object filling a tenth of the frame still gets B blocks.
"""

from dataclasses import asdict, dataclass

import numpy as np

from .motion.covariance import MotionCovariance
from .motion.homography import residual_covariances
from .motion.refined_covariance import point_variances

#: Levels of splits (spatial_blocks): 2**LEVELS blocks.
LEVELS = 4
#: Samples a block needs: with fewer than this times 2**LEVELS samples, one level less
#: (down to 8 blocks; fewer samples than that and there is no check).
MIN_PER_BLOCK = 8
#: The one-sided level of the limit: a right noise model is widened in about 1 % of fits
#: per quantity.
Z_99 = 2.3263479


@dataclass(frozen=True)
class BlockCheck:
    """blocks: B; rotation_ratio, translation_ratio: the std measured by the blocks over its
    expectation under the noise model (1 when the model holds; translation None without a
    translation); rotation_limit, translation_limit: the ratios above which the model is
    refused; widening: the variance factor applied to the noise share (1: none)."""

    blocks: int
    rotation_ratio: float
    translation_ratio: float | None
    rotation_limit: float
    translation_limit: float | None
    widening: float

    def to_dict(self) -> dict:
        return asdict(self)


def spatial_blocks(points_px: np.ndarray, levels: int) -> np.ndarray:
    """(N,) int labels in [0, 2**levels): each level splits every block in two halves by the
    rank of x (even levels) or y (odd levels) of its points (N, 2) (the lower half floor(c/2)
    of a block's c points).  O(levels N log N)."""
    pts = np.asarray(points_px, float)
    n = len(pts)
    labels = np.zeros(n, int)
    for level in range(levels):
        order = np.lexsort((pts[:, level % 2], labels))          # by block, then coordinate
        counts = np.bincount(labels, minlength=2 ** level)
        rank = np.empty(n, int)
        rank[order] = np.arange(n) - np.repeat(np.cumsum(counts) - counts, counts)
        labels = 2 * labels + (rank >= counts[labels] // 2)
    return labels


def chi2_quantile(nu: float) -> float:
    """chi^2_nu's 0.99 quantile (Wilson & Hilferty 1931; within 1 % for nu >= 1)."""
    a = 2.0 / (9.0 * nu)
    return nu * (1.0 - a + Z_99 * np.sqrt(a)) ** 3


def _block_sums(labels, blocks, J, r, S):
    """Per block: sum J_i^T J_i, sum J_i^T S_i J_i (B, P, P) and sum J_i^T r_i (B, P)."""
    onehot = np.zeros((blocks, len(labels)))
    onehot[labels, np.arange(len(labels))] = 1.0
    Jt = J.transpose(0, 2, 1)
    P = J.shape[2]
    return ((onehot @ (Jt @ J).reshape(-1, P * P)).reshape(blocks, P, P),
            (onehot @ (Jt @ S @ J).reshape(-1, P * P)).reshape(blocks, P, P),
            onehot @ np.einsum("nkp,nk->np", J, r))


def check_blocks(J: np.ndarray, r: np.ndarray, S: np.ndarray, points_px: np.ndarray,
                 translation: bool) -> BlockCheck | None:
    """The check of a least-squares fit (module docstring): J (N, k, P), r (N, k) and S
    (N, k, k), the k residuals of each sample at the optimum, their Jacobian and their
    covariance under the noise model; the parameters start with the rotation perturbation
    (3) and, with ``translation``, the translation direction's tangent (2), whose traces are
    the reported variances (cov_omega and cov_T are those blocks rotated); points_px (N, 2):
    the samples in image 1.  None with fewer than 8 * MIN_PER_BLOCK samples, or when the model
    predicts no scatter.  O(N P^2 + (B P)^3)."""
    J, r, S = (np.asarray(a, float) for a in (J, r, S))
    n, _, P = J.shape
    levels = next((lv for lv in range(LEVELS, 2, -1) if n >= MIN_PER_BLOCK * 2 ** lv), None)
    if levels is None:
        return None
    B = 2 ** levels
    Hb, Mb, sb = _block_sums(spatial_blocks(points_px, levels), B, J, r, S)
    Hinv = np.linalg.pinv(Hb.sum(0))
    A = Hb @ Hinv                                               # H_b H^-1 (B, P, P)
    AM = A @ Mb.sum(0)
    cross = A[:, None] @ Mb[None]                               # H_b H^-1 M_c (B, B, P, P)
    sigma = (-cross - cross.transpose(1, 0, 3, 2)
             + AM[:, None] @ A[None].transpose(0, 1, 3, 2))
    sigma[np.arange(B), np.arange(B)] += Mb
    sigma = sigma.transpose(0, 2, 1, 3)          # the scores' joint covariance [b, i, c, j]

    def ratio_and_limit(sel):
        Q = Hinv[:, sel] @ Hinv[sel, :]                         # q = sum_b s_b^T Q s_b
        KS = np.einsum("ik,bkcj->bicj", Q, sigma).reshape(B * P, B * P)
        mean, var = np.trace(KS), 2.0 * np.sum(KS * KS.T)
        if not mean > 0:
            return float("nan"), float("nan")
        nu = 2.0 * mean ** 2 / var
        q = float(np.sum((sb @ Q) * sb))
        return float(np.sqrt(q / mean)), float(np.sqrt(chi2_quantile(nu) / nu))

    rot, rot_limit = ratio_and_limit(slice(0, 3))
    trans, trans_limit = ratio_and_limit(slice(3, 5)) if translation else (None, None)
    if not np.isfinite([rot, rot_limit] + ([trans, trans_limit] if translation else [])).all():
        return None                           # the model predicts no scatter (noise-free data)
    over = [x ** 2 for x, lim in ((rot, rot_limit), (trans, trans_limit))
            if x is not None and x > lim]
    return BlockCheck(blocks=B, rotation_ratio=rot, translation_ratio=trans,
                      rotation_limit=rot_limit, translation_limit=trans_limit,
                      widening=float(max(over, default=1.0)))


def sampson_check(linearization, cov1: np.ndarray, cov2: np.ndarray,
                  points_px: np.ndarray) -> BlockCheck | None:
    """check_blocks of the Sampson refinement at its optimum (refined_covariance.linearize's
    ``linearization``: J, the residuals r, the weights) under the noise cov1, cov2 (focal
    units, (2, 2) or (N, 2, 2)); a weighted fit's weights w enter as sqrt(w) on J and r and w
    on the variances."""
    lin = linearization
    w = np.ones(len(lin.r)) if lin.weights is None else lin.weights
    v = w * point_variances(lin.g, cov1, cov2)
    sw = np.sqrt(w)
    return check_blocks((lin.J * sw[:, None])[:, None, :], (lin.r * sw)[:, None],
                        v[:, None, None], points_px, translation=True)


def transfer_check(J: np.ndarray, G: np.ndarray, residuals: np.ndarray, cov1: np.ndarray,
                   cov2: np.ndarray, points_px: np.ndarray, translation: bool) -> BlockCheck | None:
    """check_blocks of a homography fit: its linearization (J (N, 4, P), G (N, 4, 4)), its
    transfer residuals (N, 4) and the noise cov1, cov2 (focal units)."""
    return check_blocks(J, residuals, residual_covariances(G, cov1, cov2), points_px, translation)


def widened(errors: MotionCovariance | None, check: BlockCheck | None) -> MotionCovariance | None:
    """errors times the check's widening (unchanged without a check or a widening)."""
    if errors is None or check is None or check.widening == 1.0:
        return errors
    return errors.scaled(check.widening)


def widening_warning(check: BlockCheck | None) -> tuple[str, ...]:
    """The warning of a widened check, () otherwise."""
    if check is None or check.widening == 1.0:
        return ()
    return (f"error bars widened x{np.sqrt(check.widening):.2f}: the samples' {check.blocks} "
            "spatial blocks scatter more than the noise model allows (errors correlated over "
            "larger regions than it assumes)",)

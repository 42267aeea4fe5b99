"""First-order covariance of the Sampson refinement (refine.py), O(n): image noise and the
calibration's share.

Covariance: at the optimum ``J^T r = 0``; to first order ``dp = -(J^T J)^-1 J^T (dr/dx) dx``,
so ``Gamma_p = (J^T J)^-1 (sum_i s_i J_i^T J_i) (J^T J)^-1`` with ``s_i = g_i Sigma_i g_i^T``
and g_i (4,) the derivative of r_i with respect to (u_i, v_i, u'_i, v'_i).  Each r_i depends on
its own point only, so the sum is over points: no n x n matrix.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .covariance import MotionCovariance, _noise_blocks, inverse_right_jacobian
from .linalg import homogeneous, skew, vec
from .quaternion import fit_rotation
from .refine import coordinate_gradients, essential_jacobian, residual_jacobian
from .result import MotionResult


def point_variances(g: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """s_i = g_i blockdiag(Sigma1_i, Sigma2_i) g_i^T (N,): the variance each point's noise
    gives its residual; g (N, 4) coordinate gradients, c1, c2 (2, 2) shared or (N, 2, 2)."""
    def part(gk, c):
        return np.einsum("ni,ij,nj->n", gk, c, gk) if c.ndim == 2 else np.einsum("ni,nij,nj->n", gk, c, gk)
    return part(g[:, :2], c1) + part(g[:, 2:], c2)


def _normal_inverse(J: np.ndarray, w: np.ndarray | None = None) -> np.ndarray | None:
    """(J^T W J)^-1 (5, 5) of the residual Jacobian J (N, 5), W = diag(w) (None: identity);
    None when singular in practice."""
    JtJ = J.T @ J if w is None else (J * w[:, None]).T @ J
    return None if np.linalg.cond(JtJ) > 1e14 else np.linalg.inv(JtJ)


#: cov_p of an undetermined motion: finite, so reports stay valid JSON, and far above
#: covariance.DEGENERACY_THRESHOLD.
UNBOUNDED = 1e6 * np.eye(5)


@dataclass(frozen=True)
class Linearization:
    """The refined optimum's first-order model, shared by the noise and calibration
    covariances: J (N, 5) = dr/dp, r (N,) the Sampson distances there, g (N, 4) =
    dr/d(u, v, u', v'), weights (N,) or None, and Hinv = (J^T W J)^-1 (None when singular in
    practice)."""

    J: np.ndarray
    r: np.ndarray
    g: np.ndarray
    weights: np.ndarray | None
    Hinv: np.ndarray | None


def linearize(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
              weights: np.ndarray | None = None) -> Linearization:
    """J, g and (J^T W J)^-1 at the refined (R, T-hat) of x1_n, x2_n (N, 2).  O(n)."""
    if result.T is None:
        raise InputError("the translation vanishes: the refined covariance needs T-hat")
    X1, X2 = homogeneous(np.asarray(x1_n, float)), homogeneous(np.asarray(x2_n, float))
    J, r = residual_jacobian(X1, X2, result.R, result.T)
    g = coordinate_gradients(X1, X2, skew(result.T) @ result.R)
    w = None if weights is None else np.asarray(weights, float)
    return Linearization(J=J, r=r, g=g, weights=w, Hinv=_normal_inverse(J, w))


def refined_covariance(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
                       sigma: float | None = None, cov1: np.ndarray | None = None,
                       cov2: np.ndarray | None = None, weights: np.ndarray | None = None,
                       linearization: Linearization | None = None) -> MotionCovariance:
    """First-order covariance of the refined (R, T-hat) due to image noise (N = len(x1_n)
    points), as a MotionCovariance (same fields and conventions as
    covariance.motion_covariance).  Noise model as motion_covariance.  O(n).

    weights (N,): those of a weighted fit (refine_motion's), held fixed: the sandwich
    ``(J^T W J)^-1 (J^T W S W J) (J^T W J)^-1``, S = diag(s_i); None: unweighted.
    linearization: linearize(x1_n, x2_n, result, weights), when the caller has it."""
    lin = linearization or linearize(x1_n, x2_n, result, weights)
    c1, c2 = _noise_blocks(len(lin.J), sigma, cov1, cov2)
    s = point_variances(lin.g, c1, c2)
    ws = s if lin.weights is None else lin.weights ** 2 * s
    cov_p = UNBOUNDED if lin.Hinv is None else lin.Hinv @ ((lin.J * ws[:, None]).T @ lin.J) @ lin.Hinv
    return covariance_from_parameters(result, cov_p)


def calibration_sensitivity(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
                            dx1_dk: np.ndarray, dx2_dk: np.ndarray,
                            weights: np.ndarray | None = None,
                            linearization: Linearization | None = None) -> np.ndarray:
    """dp/dk (5, m): how the refined parameters p = (omega, delta) move with m calibration
    parameters k, by the implicit function theorem at the optimum ``J^T W r = 0``:
    ``dp/dk = -(J^T W J)^-1 J^T W (dr/dx)(dx/dk)`` (Gauss-Newton, as the noise covariance;
    W = diag(weights) of a weighted fit, held fixed; None: identity).

    dx1_dk, dx2_dk (N, 2, m): derivatives of the calibrated coordinates of each image with
    respect to k (zero where a parameter belongs to the other camera).  O(n m).
    linearization: linearize(x1_n, x2_n, result, weights), when the caller has it.
    """
    lin = linearization or linearize(x1_n, x2_n, result, weights)
    g = lin.g
    G = np.einsum("ni,nim->nm", g[:, :2], dx1_dk) + np.einsum("ni,nim->nm", g[:, 2:], dx2_dk)
    Jw = lin.J if lin.weights is None else lin.J * lin.weights[:, None]
    return np.zeros((5, G.shape[1])) if lin.Hinv is None else -lin.Hinv @ (Jw.T @ G)


def calibration_covariance(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult,
                           dx1_dk: np.ndarray, dx2_dk: np.ndarray, cov_k: np.ndarray,
                           weights: np.ndarray | None = None,
                           linearization: Linearization | None = None) -> MotionCovariance:
    """The calibration's share of the refined motion's covariance, ``(dp/dk) cov_k (dp/dk)^T``
    (see calibration_sensitivity, weights as there; cov_k (m, m)), as a MotionCovariance.
    Independent of the image noise to first order, so the two shares add (MotionCovariance.plus)."""
    if result.T is None:
        raise InputError("the translation vanishes: the refined covariance needs T-hat")
    D = calibration_sensitivity(x1_n, x2_n, result, dx1_dk, dx2_dk, weights, linearization)
    return covariance_from_parameters(result, D @ np.asarray(cov_k, float) @ D.T)


def covariance_from_parameters(result: MotionResult, cov_p: np.ndarray) -> MotionCovariance:
    """Carry a covariance of p = (omega (left perturbation of R), delta (tangent of T-hat))
    (5, 5) into a MotionCovariance of E, T-hat, q, R and the right rotation perturbation."""
    R, T = result.R, result.T
    dE, B = essential_jacobian(R, T)
    D_E = np.array([vec(d) for d in dE]).T                               # (9, 5)
    D_T = np.hstack([np.zeros((3, 3)), B])                               # (3, 5)
    D_R = np.hstack([np.array([vec(skew(e) @ R) for e in np.eye(3)]).T, np.zeros((9, 2))])
    _, q, _, _ = fit_rotation(np.eye(3), R)
    w, v = q[0], q[1:]
    D_q = np.hstack([0.5 * np.vstack([-v, w * np.eye(3) - skew(v)]), np.zeros((4, 2))])
    cov_omega = R.T @ cov_p[:3, :3] @ R          # left perturbation -> right (as motion_covariance)
    r = result.rotvec
    Jinv = inverse_right_jacobian(r)
    return MotionCovariance(cov_E=D_E @ cov_p @ D_E.T, cov_T=D_T @ cov_p @ D_T.T,
                            cov_q=D_q @ cov_p @ D_q.T, cov_R=D_R @ cov_p @ D_R.T,
                            cov_omega=cov_omega, cov_omega_T=R.T @ cov_p[:3, :] @ D_T.T,
                            cov_rotvec=Jinv @ cov_omega @ Jinv.T, rotvec=r)

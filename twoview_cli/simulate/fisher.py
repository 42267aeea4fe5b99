"""The Cramer-Rao bound of two-view motion under the image-plane likelihood.

Model: point i at time 1 is ``P_i = z_i (x_i, y_i, 1)``; at time 2 ``Q_i = R P_i + T``
(``x2 = R @ x1 + T``).  The measurements are its 4 image coordinates
``m_i = (x_i, y_i, Q_i1 / Q_i3, Q_i2 / Q_i3)`` with iid Gaussian noise of std ``sigma`` (focal
units).  Parameters: the 5 motion degrees of freedom ``p = (omega (3), delta (2))`` with
``R = exp([omega]_x) R0`` and ``T = |T| normalise(T0_hat + B delta)`` (B (3, 2) = the tangent
basis of twoview_cli.motion.refine, the parametrisation the Sampson refinement uses; |T| fixed:
the scale is not observable), and the structure ``s_i = (x_i, y_i, z_i)`` of every point.

Fisher information ``F = J^T J / sigma^2`` is block-arrowhead: each point's 4 residuals depend
on p and on its own s_i only.  The structure is eliminated point by point (Schur complement):
``F_p = sum_i (A_i - B_i C_i^-1 B_i^T) / sigma^2`` with ``A_i = J_pi^T J_pi`` (5, 5),
``B_i = J_pi^T J_si`` (5, 3), ``C_i = J_si^T J_si`` (3, 3); the bound on p is ``F_p^-1``, O(n).

Relative errors (Weng et al. Sec. V, to first order): ``||dR|| / sqrt 3 = sqrt(2/3) ||omega||``
and ``||dT_hat|| = ||delta||`` (B is orthonormal), so the bounds on their mean squares are
``2 trace(Cov_omega) / 3`` and ``trace(Cov_delta)``.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..motion.refine import tangent_basis


@dataclass(frozen=True)
class MotionBound:
    """The Cramer-Rao bound of one scene.

    cov (5, 5): bound on the covariance of p = (omega, delta).  R_rel, T_rel: bounds on the
    root mean square relative errors of R (``||dR|| / sqrt 3``) and of T-hat (``||dT_hat||``).
    """

    cov: np.ndarray
    R_rel: float
    T_rel: float


def _structure(points1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) (N, 2) and z (N,) of points (N, 3) at time 1."""
    P = np.asarray(points1, float)
    return P[:, :2] / P[:, 2:3], P[:, 2]


def projection_jacobians(points1: np.ndarray, R: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic d m_i / d p (N, 4, 5) and d m_i / d s_i (N, 4, 3) at p = 0, s = the true structure."""
    P = np.asarray(points1, float)
    n = len(P)
    xy, z = _structure(P)
    t = np.linalg.norm(T)
    B = tangent_basis(T / t)
    Q = P @ R.T + T
    RP = P @ R.T
    # d(u, v)/dQ of the projection (u, v) = (Q1, Q2) / Q3: (N, 2, 3)
    dpi = np.zeros((n, 2, 3))
    dpi[:, 0, 0] = dpi[:, 1, 1] = 1.0 / Q[:, 2]
    dpi[:, :, 2] = -Q[:, :2] / Q[:, 2:3] ** 2
    # dQ/dp: omega -> [omega]_x R P = -[R P]_x omega; delta -> |T| B  (N, 3, 5)
    dQ_dp = np.empty((n, 3, 5))
    dQ_dp[:, :, :3] = 0.0
    dQ_dp[:, 0, 1], dQ_dp[:, 0, 2] = RP[:, 2], -RP[:, 1]          # -[RP]_x, row by row
    dQ_dp[:, 1, 0], dQ_dp[:, 1, 2] = -RP[:, 2], RP[:, 0]
    dQ_dp[:, 2, 0], dQ_dp[:, 2, 1] = RP[:, 1], -RP[:, 0]
    dQ_dp[:, :, 3:] = t * B
    # dP/ds with P = z (x, y, 1): columns x, y, z  (N, 3, 3); dQ/ds = R dP/ds
    dP_ds = np.zeros((n, 3, 3))
    dP_ds[:, 0, 0] = dP_ds[:, 1, 1] = z
    dP_ds[:, :2, 2] = xy
    dP_ds[:, 2, 2] = 1.0
    Jp = np.zeros((n, 4, 5))
    Jp[:, 2:, :] = dpi @ dQ_dp
    Js = np.zeros((n, 4, 3))
    Js[:, 0, 0] = Js[:, 1, 1] = 1.0
    Js[:, 2:, :] = dpi @ (R @ dP_ds)
    return Jp, Js


def motion_fisher(points1: np.ndarray, R: np.ndarray, T: np.ndarray, sigma: float) -> np.ndarray:
    """Fisher information (5, 5) of p with the structure eliminated (Schur complement per point)."""
    Jp, Js = projection_jacobians(points1, R, T)
    A = np.einsum("nki,nkj->ij", Jp, Jp)
    Bm = np.einsum("nki,nkj->nij", Jp, Js)                      # (N, 5, 3)
    C = np.einsum("nki,nkj->nij", Js, Js)                       # (N, 3, 3)
    return (A - np.einsum("nij,njk,nlk->il", Bm, np.linalg.inv(C), Bm)) / sigma ** 2


def motion_bound(points1: np.ndarray, R: np.ndarray, T: np.ndarray, sigma: float) -> MotionBound:
    """The Cramer-Rao bound of the motion of one scene (points (N, 3) at time 1, R (3, 3), T (3,))
    under iid image noise ``sigma`` (focal units).  Raises InputError if the motion is not
    observable from the points (singular Fisher information)."""
    F = motion_fisher(points1, R, T, sigma)
    if not np.all(np.isfinite(F)) or np.linalg.cond(F) > 1e14:
        raise InputError("the motion is not observable from these points (singular Fisher information)")
    cov = np.linalg.inv(F)
    return MotionBound(cov=cov, R_rel=float(np.sqrt(2.0 * np.trace(cov[:3, :3]) / 3.0)),
                       T_rel=float(np.sqrt(np.trace(cov[3:, 3:]))))

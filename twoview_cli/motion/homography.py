"""Homography-based motion: shared machinery for the planar and the pure-rotation solvers.

When all points lie on one plane ``n^T X1 = d`` (camera-1 coordinates), or the camera only
rotates (``T = 0``, the step-4 case of Weng et al. 1989), the correspondences obey a
homography of calibrated coordinates, ``x2 ~ H x1`` with

    H = R + T-hat m^T,   m = ||T|| n / d        (plane-induced homography)
    H = R                                       (infinite homography, T = 0)

and the linear algorithm's A^T A (2.10) has a null space of more than one dimension.

Both solvers here minimise the symmetric transfer error, 4 residuals per point,

    r_i = (pi(H X_i) - x'_i,  pi(H^-1 X'_i) - x_i),   pi(y) = y[:2] / y[2],

over a minimal parametrisation p of H, by Levenberg-Marquardt, and give the first-order
covariance of p as refine.py does: at the optimum ``J^T r = 0`` and to first order
``dp = -(J^T J)^-1 J^T G dx`` with ``G_i = dr_i / dx_i`` (4 x 4, x_i = (u, v, u', v')), so

    Gamma_p = (J^T J)^-1 (sum_i J_i^T G_i Sigma_i G_i^T J_i) (J^T J)^-1,

a sum over points (each r_i depends on its own point only): O(n), no n x n matrix.
"""

from collections.abc import Callable
from typing import Any

import numpy as np

from .covariance import _noise_blocks
from .linalg import homogeneous


def transfer_residuals(X1: np.ndarray, X2: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Symmetric transfer residuals r (N, 4) = (forward (2), backward (2)), focal units.

    X1, X2: (N, 3) image vectors; H (3, 3) with ``X2 ~ H X1``."""
    y = X1 @ H.T
    z = X2 @ np.linalg.inv(H).T
    return np.hstack([y[:, :2] / y[:, 2:] - X2[:, :2], z[:, :2] / z[:, 2:] - X1[:, :2]])


def transfer_jacobian(X1: np.ndarray, X2: np.ndarray, H: np.ndarray,
                      dH: np.ndarray) -> np.ndarray:
    """J (N, 4, P): derivative of the transfer residuals with respect to P parameters whose
    effect on H is ``dH`` (P, 3, 3) (``H(p) = H + sum_k p_k dH_k`` to first order).
    X1, X2 (N, 3) image vectors; H (3, 3)."""
    Hinv = np.linalg.inv(H)
    y, z = X1 @ H.T, X2 @ Hinv.T
    f, b = y[:, :2] / y[:, 2:], z[:, :2] / z[:, 2:]
    n, P = len(X1), len(dH)
    dy = (X1 @ dH.reshape(3 * P, 3).T).reshape(n, P, 3)                  # dH_k X
    dz = -(z @ (Hinv @ dH).reshape(3 * P, 3).T).reshape(n, P, 3)        # d(H^-1 X') = -H^-1 dH H^-1 X'
    J = np.empty((n, 4, P))
    J[:, :2] = ((dy[:, :, :2] - f[:, None] * dy[:, :, 2:]) / y[:, None, 2:]).transpose(0, 2, 1)
    J[:, 2:] = ((dz[:, :, :2] - b[:, None] * dz[:, :, 2:]) / z[:, None, 2:]).transpose(0, 2, 1)
    return J


def coordinate_gradients(X1: np.ndarray, X2: np.ndarray, H: np.ndarray) -> np.ndarray:
    """G (N, 4, 4): d r_i / d(u_i, v_i, u'_i, v'_i) of the transfer residuals.
    X1, X2 (N, 3) image vectors; H (3, 3)."""
    Hinv = np.linalg.inv(H)
    y, z = X1 @ H.T, X2 @ Hinv.T
    f, b = y[:, :2] / y[:, 2:], z[:, :2] / z[:, 2:]
    G = np.zeros((len(X1), 4, 4))
    for c in range(2):
        G[:, :2, c] = (H[None, :2, c] - f * H[2, c]) / y[:, 2:]
        G[:, 2:, 2 + c] = (Hinv[None, :2, c] - b * Hinv[2, c]) / z[:, 2:]
    G[:, 0, 2] = G[:, 1, 3] = -1.0
    G[:, 2, 0] = G[:, 3, 1] = -1.0
    return G


def residual_covariances(G: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """G_i blockdiag(Sigma1_i, Sigma2_i) G_i^T (N, 4, 4): each point's noise as the covariance
    of its four transfer residuals.  G (N, 4, 4); c1, c2 (2, 2) or (N, 2, 2), focal units."""
    S = np.zeros((len(G), 4, 4))
    S[:, :2, :2] = c1
    S[:, 2:, 2:] = c2
    return G @ S @ G.transpose(0, 2, 1)


def sandwich_covariance(J: np.ndarray, G: np.ndarray, c1: np.ndarray,
                        c2: np.ndarray) -> tuple[np.ndarray, float]:
    """Gamma_p (P, P) of the module docstring.  J (N, 4, P), G (N, 4, 4); c1, c2: noise of
    image 1 and 2, (2, 2) or (N, 2, 2), focal units.  Returns (Gamma_p, cond(J^T J))."""
    M = residual_covariances(G, c1, c2)
    Jf = J.reshape(-1, J.shape[2])                        # (4N, P): sums over points by BLAS
    JtJ = Jf.T @ Jf
    mid = Jf.T @ (M @ J).reshape(-1, J.shape[2])
    cond = np.linalg.cond(JtJ)
    if not np.isfinite(cond) or cond > 1e14:
        return 1e6 * np.eye(J.shape[2]), cond     # unbounded in practice, but finite (JSON)
    Hinv = np.linalg.inv(JtJ)
    return Hinv @ mid @ Hinv, cond


def levenberg_marquardt(X1: np.ndarray, X2: np.ndarray, params: Any,
                        h_of: Callable[[Any], np.ndarray], dh_of: Callable[[Any], np.ndarray],
                        retract: Callable[[Any, np.ndarray], Any], max_iter: int = 50,
                        tol: float = 1e-12) -> tuple[Any, int, float]:
    """Minimise the transfer error over a parametrisation of H.  X1, X2 (N, 3) image vectors.

    params: the current parameters (any object); h_of(params) -> H (3, 3);
    dh_of(params) -> dH (P, 3, 3); retract(params, p (P,)) -> new params.
    -> (params, iterations, cost = sum r_i^2)."""
    r = transfer_residuals(X1, X2, h_of(params)).ravel()
    cost, lam, it = r @ r, 1e-3, 0
    for it in range(1, max_iter + 1):
        J = transfer_jacobian(X1, X2, h_of(params), dh_of(params)).reshape(len(r), -1)
        JtJ, g = J.T @ J, J.T @ r
        while True:
            try:
                p = -np.linalg.solve(JtJ + lam * np.diag(np.diag(JtJ)), g)
            except np.linalg.LinAlgError:
                return params, it, cost
            cand = retract(params, p)
            r2 = transfer_residuals(X1, X2, h_of(cand)).ravel()
            c2 = r2 @ r2
            if np.isfinite(c2) and c2 <= cost:
                break
            lam *= 10
            if lam > 1e12:
                return params, it, cost
        params, r, lam = cand, r2, max(lam / 10, 1e-12)
        done = np.linalg.norm(p) < tol or cost - c2 <= tol * cost
        cost = c2
        if done:
            break
    return params, it, cost


def nearest_rotation(M: np.ndarray) -> np.ndarray:
    """The rotation closest to M (3, 3) in the Frobenius norm (SVD, det +1).  -> (3, 3)."""
    U, _, Vt = np.linalg.svd(M)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def rotation_from_bearings(x1_n: np.ndarray, x2_n: np.ndarray) -> np.ndarray:
    """Least-squares rotation aligning the unit rays of x1_n to those of x2_n (both (N, 2)),
    ``b2 ~ R b1`` (Kabsch / the orthogonal Procrustes problem).  -> R (3, 3)."""
    b1, b2 = homogeneous(x1_n), homogeneous(x2_n)
    b1 /= np.linalg.norm(b1, axis=1, keepdims=True)
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    return nearest_rotation(b2.T @ b1)


def project(X: np.ndarray, H: np.ndarray) -> np.ndarray:
    """pi(H X_i) (N, 2) for image vectors X (N, 3) and H (3, 3)."""
    y = X @ H.T
    return y[:, :2] / y[:, 2:]


def calibration_sensitivity(J: np.ndarray, G: np.ndarray, dx1_dk: np.ndarray,
                            dx2_dk: np.ndarray) -> np.ndarray:
    """dp/dk (P, m): how the transfer-error optimum moves with m calibration parameters k, by
    the implicit function theorem at ``J^T r = 0`` (Gauss-Newton, as sandwich_covariance):
    ``dp/dk = -(J^T J)^-1 sum_i J_i^T G_i (dx_i/dk)``, x_i = (u, v, u', v').

    J (N, 4, P), G (N, 4, 4) as sandwich_covariance; dx1_dk, dx2_dk (N, 2, m): derivatives of
    each image's calibrated coordinates with respect to k.  Zeros when J^T J is singular in
    practice (the motion is then reported as unbounded by its noise share).  O(n m)."""
    dr = G[:, :, :2] @ dx1_dk + G[:, :, 2:] @ dx2_dk                       # (N, 4, m)
    Jf = J.reshape(-1, J.shape[2])
    JtJ = Jf.T @ Jf
    if not np.linalg.cond(JtJ) <= 1e14:
        return np.zeros((J.shape[2], dr.shape[2]))
    return -np.linalg.solve(JtJ, Jf.T @ dr.reshape(-1, dr.shape[2]))


def noise_share(J: np.ndarray, G: np.ndarray, sigma: float | None = None,
                cov1: np.ndarray | None = None, cov2: np.ndarray | None = None
                ) -> tuple[np.ndarray, float]:
    """The image noise's share of a transfer-error fit's parameters: sandwich_covariance with
    one ``sigma`` or cov1, cov2 (2, 2) or (N, 2, 2), focal units.  -> (cov_p (P, P), cond)."""
    c1, c2 = _noise_blocks(len(J), sigma, cov1, cov2)
    return sandwich_covariance(J, G, c1, c2)


def calibration_share(J: np.ndarray, G: np.ndarray, dx1_dk: np.ndarray, dx2_dk: np.ndarray,
                      cov_k: np.ndarray) -> tuple[np.ndarray, float]:
    """The calibration's share ``(dp/dk) cov_k (dp/dk)^T`` (calibration_sensitivity) and the
    condition number of J^T J.  -> (cov_p (P, P), cond)."""
    D = calibration_sensitivity(J, G, dx1_dk, dx2_dk)
    Jf = J.reshape(-1, J.shape[2])
    return D @ np.asarray(cov_k, float) @ D.T, float(np.linalg.cond(Jf.T @ Jf))

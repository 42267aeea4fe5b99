"""Weng, Huang & Ahuja (1989), Section III: first-order error estimation, in O(n).

Chain: image coordinates -> A (3.20) -> A^T A (3.25)-(3.28) -> h (3.24), E (3.31) -> T_s
(3.32)-(3.36) -> W (3.42) or (E, T_s) for (2.16) -> B (3.39)-(3.44) / App. C -> q (3.45) -> R
(3.46)-(3.48).  The paper's Gamma_{A^T} is block-diagonal, 9x9 per point (3.21)-(3.22); we
never form the 9n x 9n matrix but accumulate ``sum_i K_i Sigma_i K_i^T`` directly, where
``K_i = (a_i h^T + (a_i . h) I) J_i`` is the 9x4 derivative of ``A^T A h`` with respect to the
point's coordinates ``(u_i, v_i, u'_i, v'_i)``.  The garbled printed matrices (3.44), App. C and
(3.46) are replaced by Jacobians derived from (2.17), (2.21) and (2.22) (see quaternion.py).
"""

from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import InputError, ShapeError
from .linalg import eigvec_perturbation, homogeneous, rotation_axis, rotation_log, skew, sym_eig, vec
from .quaternion import fit_rotation, jacobian_q_B, jacobian_R_q, jacobians_B_CD
from .result import LinearSolution
from .weng1989 import design_matrix, w_matrix

#: Estimated relative error of E or T-hat above which the configuration is reported as
#: "degenerate or nearly degenerate".  0.1 is ~6 degrees of translation-direction error.
#: Near degeneracy the first-order estimate itself saturates (it reads ~0.2 when the actual
#: error is ~1, e.g. for |T| -> 0), so the threshold must sit well below that.
DEGENERACY_THRESHOLD = 0.1

#: vec(X^T) = PERM_T @ vec(X) for 3x3 X.
PERM_T = np.eye(9)[[0, 3, 6, 1, 4, 7, 2, 5, 8]]


@dataclass(frozen=True)
class MotionCovariance:
    """First-order covariances of the Weng et al. estimates (column-stacked vec convention).

    cov_E (9, 9), cov_T (3, 3), cov_q (4, 4), cov_R (9, 9): Gamma_E (3.31), Gamma_T-hat (3.36),
    Gamma_q (3.47), Gamma_R (3.48).  cov_omega (3, 3): of the right rotation perturbation
    ``R_est = R exp([omega]_x)``; cov_omega_T (3, 3): the cross-covariance E[omega dT-hat^T];
    cov_rotvec (3, 3): of the rotation vector rotvec (3,) of R.
    """

    cov_E: np.ndarray
    cov_T: np.ndarray
    cov_q: np.ndarray
    cov_R: np.ndarray
    cov_omega: np.ndarray
    cov_omega_T: np.ndarray
    cov_rotvec: np.ndarray
    rotvec: np.ndarray

    def plus(self, other: "MotionCovariance") -> "MotionCovariance":
        """The covariance of the sum of two independent first-order error sources (image noise
        and calibration): every matrix adds; rotvec is this one's."""
        return replace(self, **{f.name: getattr(self, f.name) + getattr(other, f.name)
                                for f in fields(self) if f.name != "rotvec"})

    def scaled(self, factor: float) -> "MotionCovariance":
        """The covariance of the same error source with its variance times ``factor``."""
        return replace(self, **{f.name: getattr(self, f.name) * factor
                                for f in fields(self) if f.name != "rotvec"})

    @property
    def E_rel(self):
        """Estimated relative error of E: sqrt(trace Gamma_E) / ||E||, ||E|| = sqrt 2."""
        return float(np.sqrt(np.trace(self.cov_E)) / np.sqrt(2.0))

    @property
    def T_rel(self):
        """Estimated ||delta T-hat|| (3.49); T-hat is a unit vector, so also its relative error."""
        return float(np.sqrt(np.trace(self.cov_T)))

    @property
    def R_rel(self):
        """Estimated ||delta R|| / sqrt 3 (3.50)."""
        return float(np.sqrt(np.trace(self.cov_R)) / np.sqrt(3.0))

    @property
    def translation_direction_std_deg(self):
        """Standard deviation of the direction of T-hat, degrees (its 2-dof tangent plane)."""
        return float(np.degrees(self.T_rel))

    @property
    def rotation_angle_std_deg(self):
        """Standard deviation of the rotation angle, degrees."""
        axis = rotation_axis(self.rotvec)
        return float(np.degrees(np.sqrt(axis @ self.cov_omega @ axis)))

    @property
    def rotation_std_deg(self):
        """Root of the expected squared rotation error angle, degrees: sqrt(trace Gamma_omega)."""
        return float(np.degrees(np.sqrt(np.trace(self.cov_omega))))

    @property
    def degenerate(self):
        """True when E or T-hat has estimated relative error above DEGENERACY_THRESHOLD."""
        return bool(not (self.E_rel <= DEGENERACY_THRESHOLD and self.T_rel <= DEGENERACY_THRESHOLD))


def ata_h_jacobian(A: np.ndarray, X1: np.ndarray, X2: np.ndarray, h: np.ndarray,
                   k: int) -> np.ndarray:
    """K_k (N, 9): derivative of ``(A^T A) h`` (3.25) w.r.t. coordinate k of each point.

    A (N, 9) of (2.8); X1, X2 (N, 3) image vectors; h (9,).

    ``d(A^T A h) = sum_i (a_i h^T + (a_i . h) I) J_i d x_i`` with J_i = d a_i / d x_i from
    (3.20): for k = 0, 1, 2, 3 (u, v, u', v') it is kron(e1, X'), kron(e2, X'), kron(X, e1),
    kron(X, e2).  h^T J_i is read off E/sqrt2 = Hm: ``h^T kron(X, X') = X'^T Hm X``.
    """
    Hm = h.reshape(3, 3, order="F")
    g = (X2 @ Hm[:, k]) if k < 2 else (X1 @ Hm[k - 2, :])
    K = A * g[:, None]
    r = (A @ h)[:, None]
    if k < 2:
        K[:, 3 * k:3 * k + 3] += r * X2
    else:
        K[:, k - 2::3] += r * X1
    return K


def _noise_blocks(n, sigma, cov1, cov2):
    """Noise covariances of image 1 and image 2 in focal units: each (2, 2) (the same for all
    points) or (N, 2, 2) (per point)."""
    if sigma is not None:
        if cov1 is not None or cov2 is not None:
            raise InputError("give either sigma or per-point covariances, not both")
        cov1 = cov2 = float(sigma) ** 2 * np.eye(2)
    if cov1 is None or cov2 is None:
        raise InputError("a noise model is needed: sigma or both cov1 and cov2")
    out = []
    for c in (cov1, cov2):
        c = np.asarray(c, dtype=float)
        if c.shape not in ((2, 2), (n, 2, 2)):
            raise ShapeError("noise covariance", f"(2, 2) or ({n}, 2, 2)", c.shape)
        if not np.isfinite(c).all():
            raise InputError("noise covariances must be finite")
        out.append(c)
    return out


def cov_h(X1: np.ndarray, X2: np.ndarray, h: np.ndarray, w: np.ndarray, H: np.ndarray,
          cov1: np.ndarray, cov2: np.ndarray) -> np.ndarray:
    """Gamma_h of (3.24)-(3.30) in O(n): ``G_h (sum_i K_i Sigma_i K_i^T) G_h^T``, G_h = H Delta H^T.

    X1, X2 (N, 3) image vectors; h (9,), w (9,), H (9, 9) from step 1; cov1, cov2: (2, 2) or
    (N, 2, 2) noise of (u, v) and (u', v').  Streams one image at a time, so peak memory is
    two (N, 9) arrays beyond A.  Returns (9, 9).
    """
    A = design_matrix(X1, X2)
    S = np.zeros((9, 9))
    for off, c in ((0, cov1), (2, cov2)):
        Ka, Kb = ata_h_jacobian(A, X1, X2, h, off), ata_h_jacobian(A, X1, X2, h, off + 1)
        if c.ndim == 2:         # one covariance for all points: weights factor out
            S += c[0, 0] * (Ka.T @ Ka) + c[1, 1] * (Kb.T @ Kb)
            if c[0, 1]:
                cross = c[0, 1] * (Ka.T @ Kb)
                S += cross + cross.T
            continue
        S += (Ka * c[:, 0, 0, None]).T @ Ka + (Kb * c[:, 1, 1, None]).T @ Kb
        if np.any(c[:, 0, 1]):
            cross = (Ka * c[:, 0, 1, None]).T @ Kb
            S += cross + cross.T
    G_h = eigvec_perturbation(w, H)
    return G_h @ S @ G_h.T


def jacobian_T_E(E: np.ndarray, T_s: np.ndarray) -> np.ndarray:
    """D_{T_s} of (3.33)-(3.35): d T_s / d vec(E), (3, 9).  E (3, 3), T_s (3,)."""
    w, H = sym_eig(E @ E.T)
    G = eigvec_perturbation(w, H)
    # d(E E^T T_s) / d vec(E) = E kron(I3, T_s^T) + kron((E^T T_s)^T, I3), both (3, 9) with
    # column 3 i + j: E[:, i] T_s[j] and delta_{a j} (E^T T_s)_i (no kron products of zeros).
    dE = (E[:, :, None] * T_s[None, None, :]).reshape(3, 9)
    dE += (np.eye(3)[:, None, :] * (E.T @ T_s)[None, :, None]).reshape(3, 9)
    return G @ dE


def jacobian_W_K(E: np.ndarray, T_s: np.ndarray) -> np.ndarray:
    """G_W of (3.42): d vec(W) / d (T_s, vec(E)), (9, 12).  E (3, 3), T_s (3,)."""
    E1, E2, E3 = E.T
    S1, S2, S3, St = skew(E1), skew(E2), skew(E3), skew(T_s)
    G = np.empty((9, 12))
    for r, row in enumerate(((S1, -St, -S3, S2), (S2, S3, -St, -S1), (S3, -S2, S1, -St))):
        for c, block in enumerate(row):
            G[3 * r:3 * r + 3, 3 * c:3 * c + 3] = block
    return G


def _skew_matrix_jacobian():
    """d vec([t]_x) / d t, (9, 3)."""
    return np.column_stack([vec(skew(e)) for e in np.eye(3)])


def jacobian_q_E(E: np.ndarray, T_s: np.ndarray, D_T: np.ndarray,
                 method: str) -> tuple[np.ndarray, np.ndarray]:
    """D_q (3.43)-(3.45) for (2.18) ("w") or Appendix C for (2.16) ("e"): (q (4,), D_q (4, 9)).

    E (3, 3), T_s (3,), D_T (3, 9) from :func:`jacobian_T_E`.

    For "e" the quaternion is that of R^T (the fit is ``||R^T C - D||``).
    """
    if method == "w":
        C, D = np.eye(3), w_matrix(E, T_s)
        _, JD = jacobians_B_CD(C, D)
        D_B = JD @ jacobian_W_K(E, T_s) @ np.vstack([D_T, np.eye(9)])
    elif method == "e":
        C, D = skew(-T_s), E.T
        JC, JD = jacobians_B_CD(C, D)
        D_B = JC @ (-_skew_matrix_jacobian()) @ D_T + JD @ PERM_T
    else:
        raise InputError(f"unknown rotation method {method!r}")
    _, q, wB, HB = fit_rotation(C, D)
    return q, jacobian_q_B(q, wB, HB) @ D_B


def jacobian_R_E(E: np.ndarray, T_s: np.ndarray,
                 method: str = "w") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(D_T (3, 9), D_q (4, 9), D_R (9, 9)): Jacobians of T_s, q and vec(R) w.r.t. vec(E).

    E (3, 3), T_s (3,)."""
    D_T = jacobian_T_E(E, T_s)
    q, D_q = jacobian_q_E(E, T_s, D_T, method)
    G_R = jacobian_R_q(q)
    D_R = G_R @ D_q if method == "w" else PERM_T @ G_R @ D_q
    return D_T, D_q, D_R


def omega_from_dR(R: np.ndarray) -> np.ndarray:
    """L (3, 9) with ``omega = L vec(dR)``, the right perturbation ``[omega]_x = R^T dR``;
    R (3, 3)."""
    # R^T E_ab = R[a, :] e_b^T for the unit matrix E_ab (column a + 3 b of vec); its unskew
    # (unskew's formula on all nine at once).
    M = (np.eye(3)[:, None, None, :] * R[None, :, :, None]).reshape(9, 3, 3)   # [b, a, i, j]
    return 0.5 * np.array([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]])


def inverse_right_jacobian(r: np.ndarray) -> np.ndarray:
    """J_r^-1 of SO(3) at rotation vector r (3,): ``d r = J_r^-1 omega``.  -> (3, 3)."""
    th = np.linalg.norm(r)
    K = skew(r)
    if th < 1e-6:
        c = 1.0 / 12.0
    else:
        c = 1.0 / th ** 2 - (1 + np.cos(th)) / (2 * th * np.sin(th))
    return np.eye(3) + 0.5 * K + c * K @ K


def motion_covariance(x1_n: np.ndarray, x2_n: np.ndarray, solution: LinearSolution,
                      sigma: float | None = None, cov1: np.ndarray | None = None,
                      cov2: np.ndarray | None = None) -> MotionCovariance:
    """First-order covariance of E, T-hat, q, R (Weng et al. (3.20)-(3.50)), O(n) time and memory.

    x1_n, x2_n: (N, 2) calibrated coordinates the solution was computed from.
    solution: the Section II steps 1-3 of ``weng1989.linear_solution``.
    sigma: isotropic image noise std in focal units (the paper's case, (3.21)); or
    cov1, cov2: per-point 2x2 noise covariances of image 1 and 2, broadcastable to (N, 2, 2).
    Returns a MotionCovariance.  Perturbations are evaluated at the noisy estimates, as the
    paper does (Sec. III, end of step 1).
    """
    if not isinstance(solution, LinearSolution):
        raise InputError("error estimation is defined for the Weng et al. algorithm: it needs its "
                         f"Section II LinearSolution, not a {type(solution).__name__}")
    X1, X2 = homogeneous(np.asarray(x1_n, float)), homogeneous(np.asarray(x2_n, float))
    c1, c2 = _noise_blocks(len(X1), sigma, cov1, cov2)
    s = solution
    cov_E = 2.0 * cov_h(X1, X2, s.h, s.eigenvalues, s.eigenvectors, c1, c2)
    D_T, D_q, D_R = jacobian_R_E(s.E, s.T_s, s.rotation_method)
    cov_T = D_T @ cov_E @ D_T.T     # Gamma_T-hat = Gamma_T_s (3.36): the sign (2.23) cancels
    cov_q = D_q @ cov_E @ D_q.T
    cov_R = D_R @ cov_E @ D_R.T
    L = omega_from_dR(s.R)
    cov_omega = L @ cov_R @ L.T
    r = rotation_log(s.R)
    Jinv = inverse_right_jacobian(r)
    return MotionCovariance(cov_E=cov_E, cov_T=cov_T, cov_q=cov_q, cov_R=cov_R,
                            cov_omega=cov_omega, cov_omega_T=L @ D_R @ cov_E @ D_T.T,
                            cov_rotvec=Jinv @ cov_omega @ Jinv.T, rotvec=r)

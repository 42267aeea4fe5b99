"""The rotation fit ``||R C - D|| = min`` of Weng et al. (2.19)-(2.22), Appendix B, and its Jacobians.

Quaternions are ``q = (q0, q1, q2, q3)`` (scalar first, Hamilton), ``R X = q * X * conj(q)``.
"""

import numpy as np

from .linalg import AXIS_SKEWS, eigvec_perturbation, skew, sym_eig

#: The axes' [e_a]_x as rows (3, 9): ``s @ _GENERATORS`` is [s]_x, row-major.
_GENERATORS = AXIS_SKEWS.reshape(3, 9)


def _b_parts(C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """The three B_i of (2.21), i = column of C, D (3, 3) -> (3, 4, 4); linear in (C, D)."""
    Bi = np.zeros((3, 4, 4))
    Bi[:, 0, 1:] = (C - D).T
    Bi[:, 1:, 0] = (D - C).T
    Bi[:, 1:, 1:] = ((C + D).T @ _GENERATORS).reshape(3, 3, 3)      # skew(d_i + c_i)
    return Bi


#: B_i of (2.21) for unit columns: _B_C[a] = B_i(e_a, 0), _B_D[a] = B_i(0, e_a), each (3, 4, 4),
#: so that B_i = sum_a C[a, i] _B_C[a] + D[a, i] _B_D[a].
_B_C = _b_parts(np.eye(3), np.zeros((3, 3)))
_B_D = _b_parts(np.zeros((3, 3)), np.eye(3))


def b_matrix(C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """B = sum_i B_i^T B_i of (2.20) with B_i of (2.21).  C, D: (3, 3) -> (4, 4).

    ``||R C - D||^2 = q^T B q`` for the unit quaternion q of R (Appendix B, (B.1)).
    """
    F = _b_parts(C, D).reshape(12, 4)                 # the B_i stacked
    return F.T @ F


def rotation_from_quaternion(q: np.ndarray) -> np.ndarray:
    """R of (2.22) from a unit quaternion q (4,) -> (3, 3)."""
    q0, q1, q2, q3 = q
    return np.array([
        [q0*q0 + q1*q1 - q2*q2 - q3*q3, 2*(q1*q2 - q0*q3), 2*(q1*q3 + q0*q2)],
        [2*(q2*q1 + q0*q3), q0*q0 - q1*q1 + q2*q2 - q3*q3, 2*(q2*q3 - q0*q1)],
        [2*(q3*q1 - q0*q2), 2*(q3*q2 + q0*q1), q0*q0 - q1*q1 - q2*q2 + q3*q3],
    ])


def fit_rotation(C: np.ndarray,
                 D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve (2.19): the rotation R minimising ||R C - D||, via the eigenproblem of (2.20).

    C, D: (3, 3).  Returns (R (3, 3), q (4,), w (4,), H (4, 4)) with q the unit eigenvector of B
    for the smallest eigenvalue (sign fixed so that q0 >= 0), w, H the eigen-decomposition of B.
    """
    w, H = sym_eig(b_matrix(C, D))
    q = H[:, 0] * (1.0 if H[0, 0] >= 0 else -1.0)
    H = H.copy()
    H[:, 0] = q
    return rotation_from_quaternion(q), q, w, H


def jacobian_R_q(q: np.ndarray) -> np.ndarray:
    """d vec(R) / d q for (2.22), the correct form of the garbled (3.46).  (4,) -> (9, 4).

    R = (q0^2 - |v|^2) I + 2 v v^T + 2 q0 [v]_x with v = (q1, q2, q3).
    """
    q0, v = q[0], np.asarray(q[1:])
    I = np.eye(3)
    J = np.empty((9, 4))
    J[:, 0] = (2 * q0 * I + 2 * skew(v)).reshape(-1, order="F")
    # dR / dv_k = -2 v_k I + 2 (e_k v^T + v e_k^T) + 2 q0 [e_k]_x, k = 0, 1, 2: (3, 3, 3)
    outer = I[:, :, None] * v[None, None, :] + v[None, :, None] * I[:, None, :]    # e_k v^T + v e_k^T
    dR = (-2 * v)[:, None, None] * I + 2 * outer + (2 * q0) * AXIS_SKEWS
    J[:, 1:] = dR.transpose(0, 2, 1).reshape(3, 9).T         # vec in column order
    return J


def jacobians_B_CD(C: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d vec(B) / d vec(C) and d vec(B) / d vec(D) of (3.39)-(3.40): each (16, 9).

    B is quadratic in (C, D), so its derivative is exactly linear (this replaces the garbled
    (3.44) and Appendix C): (3.40) on the unit perturbation of entry (a, i), column
    k = a + 3 i of vec, changes only B_i, by _B_C[a] (of C) or _B_D[a] (of D), so
    ``dB = B_i^T dB_i + dB_i^T B_i``; all 9 entries at once (symmetric, so vec in either order).
    """
    Bt = _b_parts(C, D).transpose(0, 2, 1)[:, None]              # (3 i, 1, 4, 4): B_i^T
    out = []
    for unit in (_B_C, _B_D):
        P = Bt @ unit[None]                                       # (3 i, 3 a, 4, 4)
        out.append((P + P.transpose(0, 1, 3, 2)).reshape(9, 16).T)
    return out[0], out[1]


def jacobian_q_B(q: np.ndarray, w: np.ndarray, H: np.ndarray) -> np.ndarray:
    """d q / d vec(B) of (3.45): ``H Delta H^T [q0 I4, q1 I4, q2 I4, q3 I4]``.

    q (4,) the unit quaternion, w (4,), H (4, 4) the eigen-decomposition of B.  -> (4, 16)."""
    G = eigvec_perturbation(w, H)
    return (q[None, :, None] * G[:, None, :]).reshape(4, 16)    # [c, 4 i + b] = G[c, b] q_i

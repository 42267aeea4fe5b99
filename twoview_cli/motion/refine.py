"""Optional refinement of the Section II solution: Gauss-Newton (Levenberg-Marquardt) on the
Sampson distances, O(n); its first-order covariance is in refined_covariance.py.

Weng, Huang & Ahuja (1989) Section II is linear: E minimises the algebraic ``||A h||`` (2.10),
which weights points unequally and is not the statistically optimal criterion (the authors'
later "optimal" estimation minimises image-plane errors).  Starting from the linear solution,
this module minimises the first-order geometric (Sampson) distance

    r_i = X'_i^T E X_i / sqrt((E X_i)_1^2 + (E X_i)_2^2 + (E^T X'_i)_1^2 + (E^T X'_i)_2^2),

E = [T]_x R, over the 5 degrees of freedom of (R, T-hat): ``R = exp([omega]_x) R0`` and
``T = normalise(T0 + B delta)`` with B (3, 2) an orthonormal basis of T0's tangent plane.
With few points the cost can have several minima and the linear solution can lie in the basin
of one that is not the lowest: the refinement also starts from the rank-2 members of the
pencil of A^T A's two smallest eigenvectors (``pencil_starts``) and keeps the lowest cost.

"""

import math

import numpy as np

from .linalg import AXIS_SKEWS, check_correspondences, homogeneous, rotation_exp, skew, sym_eig
from .result import MotionResult
from .weng1989 import ata_matrix, solve_r, solve_ts, structure_from_motion, translation_sign


#: The last two columns of I3; the diagonal of a 5 x 5 matrix.
_AXES_23 = np.eye(3)[:, 1:]
_DIAG5 = np.diag_indices(5)


def tangent_basis(T: np.ndarray) -> np.ndarray:
    """Orthonormal (3, 2) basis of the plane orthogonal to the unit vector T (3,): the last two
    columns of the Householder reflection ``I - v v^T / (1 + |T_1|)``, v = T + sign(T_1) e_1,
    which maps e_1 to -sign(T_1) T.  The same basis, signs included, as rows 2-3 of V^T in
    numpy's SVD of T^T (LAPACK's Householder step), to rounding, in a third of its time."""
    t0 = float(T[0])
    v = np.array([t0 + math.copysign(1.0, t0), T[1], T[2]])
    return _AXES_23 - v[:, None] * v[None, 1:] / (1.0 + abs(t0))


def _num_den(X1, X2, E):
    """E X_i, E^T X'_i (N, 3), and the Sampson numerator and squared denominator (N,)."""
    Ex1, Etx2 = X1 @ E.T, X2 @ E
    num = np.einsum("ij,ij->i", X2, Ex1)
    den = Ex1[:, 0] ** 2 + Ex1[:, 1] ** 2 + Etx2[:, 0] ** 2 + Etx2[:, 1] ** 2
    return Ex1, Etx2, num, den


def sampson_residuals(X1: np.ndarray, X2: np.ndarray, E: np.ndarray) -> np.ndarray:
    """Sampson distances r (N,) of image vectors X1, X2 (N, 3) for E (3, 3), focal units."""
    _, _, num, den = _num_den(X1, X2, E)
    return num / np.sqrt(den)



def essential_jacobian(R: np.ndarray, T: np.ndarray,
                       B: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """dE/dp at p = 0 for ``R = exp([omega]_x) R0``, ``T = normalise(T0 + B delta)``:
    (5, 3, 3), p = (omega (3), delta (2)); B (3, 2): tangent_basis(T) when the caller has it.
    -> (dE, B)."""
    B = tangent_basis(T) if B is None else B
    dE = np.empty((5, 3, 3))
    dE[:3] = skew(T) @ AXIS_SKEWS @ R
    dE[3] = skew(B[:, 0]) @ R
    dE[4] = skew(B[:, 1]) @ R
    return dE, B


def residual_jacobian(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, T: np.ndarray,
                      B: np.ndarray | None = None, parts: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """J (N, 5) = dr/dp of the Sampson distances at (R, T), and r (N,); B as in
    essential_jacobian; parts: _num_den at (R, T) when the caller has it.

    All five parameters at once: dE_k X1 for the five k is one (N, 3) x (3, 15) product, the
    numerator's derivative ``X2^T dE_k X1`` its rows against X2, and the denominator needs the
    first two rows of dE_k X1 and of dE_k^T X2 (one more (N, 3) x (3, 10) product)."""
    Ex1, Etx2, num, den = _num_den(X1, X2, skew(T) @ R) if parts is None else parts
    dE, _ = essential_jacobian(R, T, B)                                # (5, 3, 3)
    n = len(X1)
    A = (X1 @ dE.reshape(15, 3).T).reshape(n, 5, 3)                    # dE_k X1
    dnum = np.einsum("nkj,nj->nk", A, X2)                              # (N, 5)
    C = (X2 @ dE[:, :, :2].transpose(1, 0, 2).reshape(3, 10)).reshape(n, 5, 2)   # of dE_k^T X2
    dden = 2 * (Ex1[:, None, 0] * A[:, :, 0] + Ex1[:, None, 1] * A[:, :, 1]
                + Etx2[:, None, 0] * C[:, :, 0] + Etx2[:, None, 1] * C[:, :, 1])
    root = np.sqrt(den)
    J = dnum / root[:, None] - (0.5 * num / (den * root))[:, None] * dden
    return J, num / root


def coordinate_gradients(X1: np.ndarray, X2: np.ndarray, E: np.ndarray) -> np.ndarray:
    """g (N, 4): dr_i / d(u_i, v_i, u'_i, v'_i) of the Sampson distances."""
    Ex1, Etx2, num, den = _num_den(X1, X2, E)
    g = np.empty((len(X1), 4))
    for k, (img, c) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        if img == 0:        # d/du_c of X1: E X1 changes by E[:, c], E^T X2 does not
            dnum = Etx2[:, c]
            dden = 2 * (Ex1[:, 0] * E[0, c] + Ex1[:, 1] * E[1, c])
        else:               # d/du'_c of X2
            dnum = Ex1[:, c]
            dden = 2 * (Etx2[:, 0] * E[c, 0] + Etx2[:, 1] * E[c, 1])
        g[:, k] = dnum / np.sqrt(den) - 0.5 * num * dden / den ** 1.5
    return g


def _retract(R, T, p, B=None):
    R = rotation_exp(p[:3]) @ R
    T = T + (tangent_basis(T) if B is None else B) @ p[3:]
    return R, T / math.sqrt(T @ T)                  # np.linalg.norm's arithmetic, without its overhead


def refine_rt(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, T: np.ndarray, max_iter: int = 50,
              tol: float = 1e-12, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Levenberg-Marquardt on the Sampson distances from (R (3, 3), T (3,) unit).
    -> (R, T, iterations, cost) with cost = sum w_i r_i^2 (weights (N,), None: all 1).
    Weights 1/s_i (point_variances) give the maximum-likelihood fit under per-point noise."""
    sw = None if weights is None else np.sqrt(np.asarray(weights, float))
    B = tangent_basis(T)                       # one basis per iterate: Jacobian and retraction
    J, r = residual_jacobian(X1, X2, R, T, B)
    if sw is not None:
        J, r = J * sw[:, None], r * sw
    cost, lam = r @ r, 1e-3
    for it in range(1, max_iter + 1):
        JtJ, g = J.T @ J, J.T @ r
        while True:
            try:
                damped = JtJ.copy()
                damped[_DIAG5] += lam * JtJ[_DIAG5]             # JtJ + lam diag(JtJ)
                p = -np.linalg.solve(damped, g)
            except np.linalg.LinAlgError:
                return R, T, it, cost
            R2, T2 = _retract(R, T, p, B)
            parts = _num_den(X1, X2, skew(T2) @ R2)
            r2 = parts[2] / np.sqrt(parts[3])
            if sw is not None:
                r2 = r2 * sw
            c2 = r2 @ r2
            if c2 <= cost:
                break
            lam *= 10
            if lam > 1e12:
                return R, T, it, cost
        R, T, lam = R2, T2, max(lam / 10, 1e-12)
        done = math.sqrt(p @ p) < tol or cost - c2 <= tol * cost
        cost = c2
        if done:
            break
        B = tangent_basis(T)
        J, r = residual_jacobian(X1, X2, R, T, B, parts)
        if sw is not None:
            J, r = J * sw[:, None], r * sw
    return R, T, it, cost


def pencil_starts(X1: np.ndarray, X2: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Further starting poses [(R (3, 3), T (3,) unit)] for the refinement: the rank-2 members
    ``E = F1 + l F2`` of the pencil of the two smallest eigenvectors of A^T A (2.8)-(2.10)
    (the real roots l of ``det E = 0``, a cubic, as in the seven-point algorithm), each
    decomposed by steps 2-3 (2.12)-(2.18) with the sign of T-hat by (2.23).

    With few points (lambda_1 and lambda_2 of (2.10) not well apart) the linear solution can lie
    in the basin of a local minimum of the Sampson cost; the lower minima then lie near other
    rank-2 members of this pencil (Fig. 7/8 set-up, 13 points: from these starts LM reached
    every lower minimum that a start from the true motion reached).  O(n) (A^T A from the
    moments, no (N, 9) matrix).
    """
    _, H = sym_eig(ata_matrix(X1, X2))
    F1, F2 = H[:, 0].reshape(3, 3, order="F"), H[:, 1].reshape(3, 3, order="F")
    ls = np.array([-1.0, 0.0, 1.0, 2.0])                 # the cubic det(F1 + l F2), interpolated
    coef = np.polyfit(ls, [np.linalg.det(F1 + l * F2) for l in ls], 3)
    starts = []
    for l in np.roots(coef) if np.any(coef) else ():
        if abs(l.imag) > 1e-9 * max(1.0, abs(l)):
            continue
        E = F1 + l.real * F2
        E *= np.sqrt(2.0) / np.linalg.norm(E)
        T_s = solve_ts(E, X1, X2)
        R, _ = solve_r(E, T_s, "w")
        starts.append((R, translation_sign(T_s, X1, X2, R) * T_s))
    return starts


def refine_global(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, T: np.ndarray,
                  max_iter: int = 50, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """refine_rt (weights as there) from (R, T) and from each of pencil_starts; the lowest cost
    wins (the given start on ties, within a relative 1e-9), and T-hat's sign is then (2.23)'s:
    the Sampson cost is the same for -T-hat, so a start from another pencil member may end at
    the right E with the wrong sign (on exact data, where every cost is rounding, 7 of 60 random
    scenes did).  -> (R, T, cost)."""
    R, T, _, cost = refine_rt(X1, X2, R, T, max_iter, weights=weights)
    for R0, T0 in pencil_starts(X1, X2):
        R1, T1, _, c1 = refine_rt(X1, X2, R0, T0, max_iter, weights=weights)
        if c1 < cost * (1 - 1e-9):
            R, T, cost = R1, T1, c1
    return R, T * translation_sign(T, X1, X2, R), cost


def refine_motion(x1_n: np.ndarray, x2_n: np.ndarray, result: MotionResult, alpha: float = 1e-9,
                  max_iter: int = 50, weights: np.ndarray | None = None) -> MotionResult:
    """Refine a motion estimate by minimising the Sampson distances.  -> MotionResult
    (algorithm "weng+sampson"; E = [T]_x R, depths and corrected points recomputed by
    (2.24)-(2.25)).

    x1_n, x2_n: (N, 2) calibrated coordinates the result came from.  Levenberg-Marquardt runs
    from the result and from the rank-2 members of the linear solution's eigenvector pencil
    (pencil_starts); the lowest cost wins.  A result whose translation vanishes (step 4) is
    returned unchanged: the Sampson cost needs T-hat.  weights (N,): w_i of the cost
    ``sum w_i r_i^2`` (None: all 1; 1/s_i of point_variances: the weighted, ML-like fit).
    """
    if result.T is None:
        return result
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    R, T, _ = refine_global(X1, X2, result.R, result.T, max_iter, weights)
    return structure_from_motion("weng+sampson", x1, x2, X1, X2, skew(T) @ R, R, T, alpha,
                                 sign_rule=False)

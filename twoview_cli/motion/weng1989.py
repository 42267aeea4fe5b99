"""Weng, Huang & Ahuja (1989), Section II: the closed-form two-view motion algorithm.

Inputs are (N, 2) arrays of calibrated image coordinates (focal-length units, undistorted) of
the same points in image 1 and image 2; ``x2 = R @ x1 + T`` maps camera-1 to camera-2 coordinates.
"""

import numpy as np

from ..errors import InputError
from .linalg import check_correspondences, cross_rows, homogeneous, rowdot, skew, sym_eig
from .quaternion import fit_rotation
from .result import LinearSolution, MotionResult

#: "w" solves (2.18) ``||R - W||`` (the default: it uses E and T_s symmetrically and is the
#: method the paper's error analysis (3.41)-(3.44) follows first); "e" solves (2.16)
#: ``||R^T [-T_s]_x - E^T||`` (Appendix C).  Both agree to 1e-12 without noise.
ROTATION_METHODS = ("w", "e")

#: lambda_2 / lambda_9 of A^T A below this means rank(A) < 8 numerically (Sec. III, step 1).
RANK_TOL = 1e-12


def design_matrix(X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """A of (2.8): row i is ``(u u', u v', u, v u', v v', v, u', v', 1) = kron(X_i, X'_i)``.

    X1, X2: (N, 3) image vectors (u, v, 1) -> (N, 9).
    """
    A = np.empty((len(X1), 9))
    for j in range(3):
        np.multiply(X2, X1[:, j:j + 1], out=A[:, 3 * j:3 * j + 3])
    return A


#: MONOMIAL[a, b]: index of X_a X_b in (1, u, v, uu, uv, vv) for X = (u, v, 1).
MONOMIAL = np.array([[3, 4, 1], [4, 5, 2], [1, 2, 0]])


def _monomials(X):
    """(6, N) rows 1, u, v, u^2, uv, v^2 of image vectors X (N, 3) = (u, v, 1)."""
    u, v = X[:, 0], X[:, 1]
    P = np.empty((6, len(X)))
    P[0], P[1], P[2] = 1.0, u, v
    np.multiply(u, u, out=P[3])
    np.multiply(u, v, out=P[4])
    np.multiply(v, v, out=P[5])
    return P


def ata_matrix(X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """A^T A of (2.8)-(2.10) without forming A (N, 9): ``(A^T A)[3a+b, 3c+d] =
    sum_i X_ia X_ic X'_ib X'_id``, read from the 6 x 6 moments of the monomials
    (1, u, v, u^2, uv, v^2) of the two images.  X1, X2: (N, 3) with third coordinate 1 -> (9, 9).
    """
    M = _monomials(X1) @ _monomials(X2).T
    return M[MONOMIAL[:, None, :, None], MONOMIAL[None, :, None, :]].reshape(9, 9)


def solve_e(X1: np.ndarray,
            X2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step 1, (2.8)-(2.11): h = unit eigenvector of A^T A for its smallest eigenvalue.

    X1, X2: (N, 3) image vectors (u, v, 1).

    Returns (E (3, 3) = sqrt(2) [h1 h4 h7; h2 h5 h8; h3 h6 h9], h (9,), w (9,), H (9, 9)).
    """
    w, H = sym_eig(ata_matrix(X1, X2))
    h = H[:, 0]
    return np.sqrt(2.0) * h.reshape(3, 3, order="F"), h, w, H


def solve_ts(E: np.ndarray, X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """Step 2, (2.12)-(2.13): T_s = unit eigenvector of E E^T for the smallest eigenvalue,
    its sign chosen by (2.13) summed over all points, so that E = [T_s]_x R.

    E (3, 3); X1, X2: (N, 3) image vectors.  -> (3,)."""
    _, H = sym_eig(E @ E.T)
    T_s = H[:, 0]
    # sum_i (T_s x X'_i) . (E X_i) = -sum_i X'_i^T [T_s]_x E X_i = -trace([T_s]_x E S),
    # S = sum_i X_i X'_i^T: one 3x3 moment matrix instead of n cross products.
    S = X1.T @ X2
    if -np.sum((skew(T_s) @ E) * S.T) < 0:
        T_s = -T_s
    return T_s


def w_matrix(E: np.ndarray, T_s: np.ndarray) -> np.ndarray:
    """W of (2.17): columns ``E_1 x T_s + E_2 x E_3`` and cyclic.  E (3, 3), T_s (3,) -> (3, 3);
    R = W without noise."""
    cols = E.T                                                  # rows E_1, E_2, E_3
    return (cross_rows(cols, T_s[None, :]) + cross_rows(cols[[1, 2, 0]], cols[[2, 0, 1]])).T


def solve_r(E: np.ndarray, T_s: np.ndarray, method: str = "w") -> tuple[np.ndarray, np.ndarray]:
    """Step 3: R by (2.18) (method "w") or (2.16) (method "e"), both through (2.19)-(2.22).

    E (3, 3), T_s (3,).

    (2.16) is ``||R^T C - D||`` with C = [-T_s]_x, D = E^T: we fit R^T and transpose.
    Returns (R (3, 3), q (4,)) with q the quaternion of the fitted matrix (R, or R^T for "e").
    """
    if method == "w":
        R, q, _, _ = fit_rotation(np.eye(3), w_matrix(E, T_s))
        return R, q
    if method == "e":
        Rt, q, _, _ = fit_rotation(skew(-T_s), E.T)
        return Rt.T, q
    raise InputError(f"rotation method must be one of {ROTATION_METHODS}, got {method!r}")


def translation_vanishes(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, alpha: float,
                         RX1: np.ndarray | None = None) -> bool:
    """Step 4 test: ``||X'_i x R X_i|| / (||X'_i|| ||X_i||) <= alpha`` for all i.

    X1, X2: (N, 3) image vectors; R (3, 3); RX1: optional precomputed ``X1 @ R.T`` (N, 3).
    A prefix of 64 points is tested first: with T != 0 almost every point fails, so the full
    test is rarely needed (same result).
    """
    RX1 = X1 @ R.T if RX1 is None else RX1
    for k in (64, None):
        a, b, c1 = X2[:k], RX1[:k], X1[:k]
        cross = cross_rows(a, b)
        if not np.all(rowdot(cross, cross) <= alpha ** 2 * rowdot(c1, c1) * rowdot(a, a)):
            return False
    return True


def translation_sign(T_s: np.ndarray, X1: np.ndarray, X2: np.ndarray, R: np.ndarray,
                     RX1: np.ndarray | None = None) -> float:
    """Step 4, (2.23) summed over all points: +1 if T-hat = T_s, else -1.

    T_s (3,); X1, X2: (N, 3) image vectors; R (3, 3); RX1: optional precomputed ``X1 @ R.T``
    (N, 3).
    """
    RX1 = X1 @ R.T if RX1 is None else RX1
    # (T x X').(X' x RX) = (T.X')(X'.RX) - (T.RX)(X'.X')  (Binet-Cauchy)
    s = np.sum((X2 @ T_s) * rowdot(X2, RX1) - (RX1 @ T_s) * rowdot(X2, X2))
    return 1.0 if s > 0 else -1.0


def relative_depths(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, T: np.ndarray,
                    RX1: np.ndarray | None = None) -> np.ndarray:
    """Step 5, (2.24)-(2.25): least squares ``[X'_i, -R X_i] (z'_i, z_i)^T = T``, vectorised.

    X1, X2: (N, 3); R: (3, 3); T: (3,) unit; RX1: optional precomputed ``X1 @ R.T``.
    Returns (N, 2) columns (z'_i, z_i) / ||T||; rows are NaN where the two rays are parallel
    (no depth).
    """
    a = X1 @ R.T if RX1 is None else RX1          # the normal equations below use -a
    b = X2
    # 2x2 normal equations [[b.b, -b.a], [-a.b, a.a]] (z', z) = (b.T, -a.T), in closed form.
    bb, ba, aa = rowdot(b, b), rowdot(b, a), rowdot(a, a)
    bt, at = b @ T, a @ T
    det = bb * aa - ba * ba
    det[~(det > 1e-14 * bb * aa)] = np.nan
    out = np.empty((len(b), 2))
    np.divide(aa * bt - ba * at, det, out=out[:, 0])
    np.divide(ba * bt - bb * at, det, out=out[:, 1])
    return out


def corrected_points(X1: np.ndarray, X2: np.ndarray, R: np.ndarray, T: np.ndarray,
                     depths: np.ndarray,
                     RX1: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rigidity-corrected points (end of Section II), in units of ||T||.

    X1, X2: (N, 3) image vectors; R (3, 3); T (3,); depths (N, 2) from :func:`relative_depths`.

    ``x'_i = (R (z_i X_i) + T + z'_i X'_i) / 2`` at t2 and ``x_i = R^T (x'_i - T)`` at t1.
    RX1: optional precomputed ``X1 @ R.T``.  Returns (points1 (N, 3), points2 (N, 3)).
    """
    p2 = depths[:, 1:2] * (X1 @ R.T if RX1 is None else RX1)
    p2 += depths[:, 0:1] * X2
    p2 += T
    p2 *= 0.5
    p1 = (p2 - T) @ R
    return p1, p2


def reprojection_residuals(x1_n: np.ndarray, x2_n: np.ndarray, points1: np.ndarray,
                           points2: np.ndarray) -> np.ndarray:
    """Image distances (d_i, d'_i) (N, 2) between projected corrected points and the data
    (Sec. V-D).  x1_n, x2_n (N, 2) calibrated coordinates; points1, points2 (N, 3)."""
    out = np.empty((len(x1_n), 2))
    for k, (p, x) in enumerate(((points1, x1_n), (points2, x2_n))):
        z = p[:, 2]
        out[:, k] = np.hypot(p[:, 0] / z - x[:, 0], p[:, 1] / z - x[:, 1])
    return out


def image_error(residuals: np.ndarray) -> float:
    """Standard image error ``sqrt(sum(d_i^2 + d'_i^2) / 2n)`` of Section V-D (focal units),
    from the (N, 2) residuals of :func:`reprojection_residuals`."""
    return float(np.sqrt(np.sum(residuals ** 2) / (2 * len(residuals))))


def structure_from_motion(algorithm: str, x1: np.ndarray, x2: np.ndarray, X1: np.ndarray,
                          X2: np.ndarray, E: np.ndarray, R: np.ndarray, T_s: np.ndarray,
                          alpha: float, sign_rule: bool = True,
                          flags: tuple[str, ...] = ()) -> MotionResult:
    """Steps 4-5 and the image error, shared by every algorithm.

    x1, x2 (N, 2) calibrated coordinates and X1, X2 (N, 3) their image vectors; E, R (3, 3);
    T_s (3,) unit.  With ``sign_rule`` the sign of T-hat is chosen from T_s by (2.23), else
    T_s is taken as T-hat (baselines choose their own sign).  ``flags`` are carried into the
    result.  -> MotionResult.
    """
    flags = list(flags)
    RX1 = X1 @ R.T
    if translation_vanishes(X1, X2, R, alpha, RX1):
        flags.append("translation_vanishes")
        return MotionResult(algorithm=algorithm, R=R, T=None, E=E, translation_vanishes=True,
                            depths=None, points1=None, points2=None, residuals=None,
                            image_error=float("nan"), flags=tuple(flags))
    T = T_s * translation_sign(T_s, X1, X2, R, RX1) if sign_rule else T_s
    depths = relative_depths(X1, X2, R, T, RX1)
    p1, p2 = corrected_points(X1, X2, R, T, depths, RX1)
    if np.any(~(depths > 0)) or np.any(~(p1[:, 2] > 0)) or np.any(~(p2[:, 2] > 0)):
        flags.append("negative_depths")
    with np.errstate(invalid="ignore", divide="ignore"):
        res = reprojection_residuals(x1, x2, p1, p2)
    return MotionResult(algorithm=algorithm, R=R, T=T, E=E, translation_vanishes=False,
                        depths=depths, points1=p1, points2=p2, residuals=res,
                        image_error=image_error(res), flags=tuple(flags))


def linear_solution(x1_n: np.ndarray, x2_n: np.ndarray, rotation_method: str = "w") -> LinearSolution:
    """Weng, Huang & Ahuja (1989) Section II, steps 1-3, eqs. (2.8)-(2.22): E, T_s and R with
    the internals Section III needs.

    x1_n, x2_n: (N, 2) calibrated coordinates in images 1 and 2, N >= 8.
    rotation_method: "w" for (2.18) (default) or "e" for (2.16).
    Raises InputError/ShapeError for invalid input.
    """
    if rotation_method not in ROTATION_METHODS:
        raise InputError(f"rotation method must be one of {ROTATION_METHODS}, got {rotation_method!r}")
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    E, h, w, H = solve_e(X1, X2)
    T_s = solve_ts(E, X1, X2)
    R, q = solve_r(E, T_s, rotation_method)
    return LinearSolution(E=E, h=h, eigenvalues=w, eigenvectors=H, T_s=T_s, q=q, R=R,
                          rotation_method=rotation_method)


def motion_from_linear(x1_n: np.ndarray, x2_n: np.ndarray, solution: LinearSolution,
                       alpha: float = 1e-9) -> MotionResult:
    """Steps 4-5 of Section II, (2.23)-(2.25), from the steps 1-3 ``solution`` on the same
    (N, 2) calibrated coordinates.  A rank-deficient A (lambda_2 ~ 0, Sec. III step 1) is
    flagged "rank_deficient".  -> MotionResult (algorithm "weng")."""
    x1, x2 = check_correspondences(x1_n, x2_n)
    w = solution.eigenvalues
    flags = ("rank_deficient",) if w[1] <= RANK_TOL * max(w[-1], 1e-300) else ()
    return structure_from_motion("weng", x1, x2, homogeneous(x1), homogeneous(x2), solution.E,
                                 solution.R, solution.T_s, alpha, flags=flags)


def estimate_motion(x1_n: np.ndarray, x2_n: np.ndarray, rotation_method: str = "w",
                    alpha: float = 1e-9) -> MotionResult:
    """Weng, Huang & Ahuja (1989) Section II, steps 1-5, eqs. (2.8)-(2.25).

    x1_n, x2_n: (N, 2) calibrated coordinates in images 1 and 2, N >= 8.
    rotation_method: "w" for (2.18) (default) or "e" for (2.16).
    alpha: threshold of the step-4 test T ~ 0 (radians of ray misalignment; 0 without noise).
    Returns a MotionResult; raises InputError/ShapeError for invalid input.  A degenerate but
    valid configuration is flagged ("rank_deficient"; the eigenvalues are in
    :func:`linear_solution`).
    """
    return motion_from_linear(x1_n, x2_n, linear_solution(x1_n, x2_n, rotation_method), alpha)

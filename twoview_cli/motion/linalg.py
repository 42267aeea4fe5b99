"""Small shared linear-algebra helpers and input validation for the motion modules."""

import numpy as np

from ..errors import InputError, ShapeError


def skew(x):
    """``[x]_x`` of Weng et al. (2.1): ``skew(x) @ y == cross(x, y)``.  x: (3,) -> (3, 3)."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def unskew(S):
    """Inverse of :func:`skew` on the antisymmetric part of S (3, 3) -> (3,)."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def vec(M):
    """Column-stacked vector of a matrix, the paper's (3.5) convention.  (m, k) -> (m*k,)."""
    return np.asarray(M).reshape(-1, order="F")


def homogeneous(x):
    """(N, 2) image coordinates -> (N, 3) image vectors ``(u, v, 1)``."""
    X = np.empty((len(x), 3))
    X[:, :2] = x
    X[:, 2] = 1.0
    return X


def rowdot(a, b):
    """Row-wise dot products of two (N, k) arrays -> (N,)."""
    return np.einsum("ij,ij->i", a, b)


def sym_eig(M):
    """Eigen-decomposition of a symmetric matrix, eigenvalues ascending: (w, H) with H orthonormal."""
    w, H = np.linalg.eigh(0.5 * (M + M.T))
    return w, H


def eigvec_perturbation(w, H, k=0):
    """``H Delta H^T`` of Weng et al. (3.17)-(3.18) for the eigenvector of the k-th eigenvalue.

    ``delta_x = H Delta H^T Delta_A x`` to first order, with
    ``Delta = diag{(lam_k - lam_j)^-1, j != k; 0 at j = k}``.  w: (m,), H: (m, m) -> (m, m).
    """
    gaps = w[k] - w
    with np.errstate(divide="ignore"):
        inv = np.where(np.arange(len(w)) == k, 0.0, 1.0 / gaps)
    return (H * inv) @ H.T


def check_correspondences(x1_n, x2_n, min_points=8):
    """Validate two (N, 2) arrays of calibrated coordinates; return them as float64.

    Raises ShapeError for wrong shapes, InputError for non-finite values or too few points.
    """
    x1 = np.asarray(x1_n, dtype=np.float64)
    x2 = np.asarray(x2_n, dtype=np.float64)
    for name, x in (("x1_n", x1), ("x2_n", x2)):
        if x.ndim != 2 or x.shape[1] != 2:
            raise ShapeError(name, "(N, 2)", x.shape)
    if x1.shape != x2.shape:
        raise ShapeError("x2_n", f"{x1.shape} (same as x1_n)", x2.shape)
    if not (np.isfinite(x1).all() and np.isfinite(x2).all()):
        bad = int((~np.isfinite(x1).all(1) | ~np.isfinite(x2).all(1)).sum())
        raise InputError(f"{bad} correspondence(s) contain NaN or inf; remove them first")
    if len(x1) < min_points:
        raise InputError(f"at least {min_points} correspondences are needed, got {len(x1)}")
    return x1, x2

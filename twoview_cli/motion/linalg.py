"""Small shared linear-algebra helpers and input validation for the motion modules."""

import math

import numpy as np

from ..errors import InputError, ShapeError


def skew(x: np.ndarray) -> np.ndarray:
    """``[x]_x`` of Weng et al. (2.1): ``skew(x) @ y == cross(x, y)``.  x: (3,) -> (3, 3)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 2] = -x[2], x[1], -x[0]
    S[1, 0], S[2, 0], S[2, 1] = x[2], -x[1], x[0]
    return S


#: [e_k]_x of the three axes (3, 3, 3): the rotation's generators.
AXIS_SKEWS = np.array([skew(e) for e in np.eye(3)])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of a, b (N, 3) -> (N, 3): np.cross's arithmetic without its
    per-call overhead (axis handling), for the small arrays of the per-trial paths."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def unskew(S: np.ndarray) -> np.ndarray:
    """Inverse of :func:`skew` on the antisymmetric part of S (3, 3) -> (3,)."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def vec(M: np.ndarray) -> np.ndarray:
    """Column-stacked vector of a matrix, the paper's (3.5) convention.  (m, k) -> (m*k,)."""
    return np.asarray(M).reshape(-1, order="F")


def homogeneous(x: np.ndarray) -> np.ndarray:
    """(N, 2) image coordinates -> (N, 3) image vectors ``(u, v, 1)``."""
    X = np.empty((len(x), 3))
    X[:, :2] = x
    X[:, 2] = 1.0
    return X


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of two (N, k) arrays -> (N,)."""
    return np.einsum("ij,ij->i", a, b)


def sym_eig(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition of a symmetric matrix M (m, m), eigenvalues ascending: (w (m,),
    H (m, m)) with H orthonormal."""
    w, H = np.linalg.eigh(0.5 * (M + M.T))
    return w, H


def eigvec_perturbation(w: np.ndarray, H: np.ndarray, k: int = 0) -> np.ndarray:
    """``H Delta H^T`` of Weng et al. (3.17)-(3.18) for the eigenvector of the k-th eigenvalue.

    ``delta_x = H Delta H^T Delta_A x`` to first order, with
    ``Delta = diag{(lam_k - lam_j)^-1, j != k; 0 at j = k}``.  w: (m,), H: (m, m) -> (m, m).
    """
    gaps = w[k] - w
    with np.errstate(divide="ignore"):
        inv = np.where(np.arange(len(w)) == k, 0.0, 1.0 / gaps)
    return (H * inv) @ H.T


def check_correspondences(x1_n: np.ndarray, x2_n: np.ndarray,
                          min_points: int = 8) -> tuple[np.ndarray, np.ndarray]:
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


def rotation_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues: ``exp([w]_x)`` for a rotation vector w (3,) -> (3, 3)."""
    w = np.asarray(w, dtype=float)
    th = math.sqrt(w @ w)                       # np.linalg.norm's arithmetic, without its overhead
    if th < 1e-12:
        return np.eye(3) + skew(w)
    K = skew(w / th)
    return np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of a rotation matrix R (3, 3), angle in [0, pi]: through the unit
    quaternion (Shepperd's largest-component choice), robust at every angle."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    d = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(d))
    if k == 0:
        w = np.sqrt(max(1.0 + tr, 0.0)) / 2
        q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                      (R[1, 0] - R[0, 1]) / (4 * w)])
    else:
        i, j, l = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = np.sqrt(max(1.0 + 2 * R[i, i] - tr, 0.0)) / 2
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[l] = (R[l, i] + R[i, l]) / (4 * v[i])
        q = np.array([(R[l, j] - R[j, l]) / (4 * v[i]), *v])
    if q[0] < 0:
        q = -q
    s = np.linalg.norm(q[1:])
    if s < 1e-15:
        return 2.0 * q[1:]
    return 2.0 * np.arctan2(s, q[0]) * q[1:] / s


def rotation_axis(rotvec: np.ndarray) -> np.ndarray:
    """Unit axis (3,) of a rotation vector (3,); (0, 0, 1) by convention for a null rotation.

    The one place this convention is written (results, covariances and metrics use it)."""
    n = np.linalg.norm(rotvec)
    return np.asarray(rotvec) / n if n > 0 else np.array([0.0, 0.0, 1.0])

"""Tsai & Huang (1984), the baseline: e9 = 1 least squares (36) and the SVD of Theorem I.

Their E (eq. 7) is ``G R`` with ``G = -[T]_x`` and the same constraint ``X'^T E X = 0`` (eq. 6),
so it equals Weng's E up to scale and sign; results are returned in Weng's convention.
"""

import numpy as np

from ..errors import InputError
from .linalg import check_correspondences, homogeneous, skew
from .result import MotionResult
from .weng1989 import design_matrix, relative_depths, solve_e, structure_from_motion


def solve_e_e9(X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """E with e9 = 1 by least squares of (36), scaled to ||E|| = sqrt(2).  -> (3, 3).

    X1, X2: (N, 3) image vectors.  Tsai-Huang's e1..e9 run row-wise; row i of (36) is
    ``(X'X, X'Y, X', Y'X, Y'Y, Y', X, Y) e = -1``.
    """
    # Same equations as (36) in another column order: column 3c + r of A multiplies E[r, c],
    # and the last column (e9) is the constant 1.
    A = design_matrix(X1, X2)
    e, *_ = np.linalg.lstsq(A[:, :8], -A[:, 8], rcond=None)
    E = np.append(e, 1.0).reshape(3, 3, order="F")
    return np.sqrt(2.0) * E / np.linalg.norm(E)


def rotations_theorem1(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two rotations (3, 3) of Theorem I, (15)-(17), of E (3, 3):
    ``U [[0,-+1,0],[+-1,0,0],[0,0,s]] V^T``."""
    U, _, Vt = np.linalg.svd(E)
    s = np.linalg.det(U) * np.linalg.det(Vt)
    W1 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, s]])
    return U @ W1 @ Vt, U @ W1.T @ Vt


def translation_from_squares(E: np.ndarray) -> np.ndarray:
    """Unit translation direction (up to sign) from E (3, 3) by E E^T = -G^2, Tsai-Huang (18)-(24).

    Magnitudes from the diagonal (22)-(24), signs from the off-diagonals (19)-(21) relative to
    the largest component, which keeps every direction well defined.  -> (3,).
    """
    P = E @ E.T
    tr = np.trace(P)
    mag = np.sqrt(np.clip(0.5 * tr - np.diag(P), 0.0, None))
    k = int(np.argmax(mag))
    T = mag * np.sign(-P[:, k])
    T[k] = mag[k]
    return T / np.linalg.norm(T)


def translation_from_ratios(E: np.ndarray) -> np.ndarray:
    """Unit translation direction (up to sign) of E (3, 3) by the ratio formula of Theorem I:
    ``(phi1.phi2 / phi2.phi3, phi1.phi2 / phi1.phi3, 1)``.  Ill-defined when Delta z = 0 or two
    components vanish: the special cases that Weng et al. (Sec. V-A) point out.  -> (3,)."""
    p1, p2, p3 = E
    with np.errstate(divide="ignore", invalid="ignore"):
        T = np.array([(p1 @ p2) / (p2 @ p3), (p1 @ p2) / (p1 @ p3), 1.0])
        T = T / np.linalg.norm(T)
    return T


def choose_positive_depths(X1: np.ndarray, X2: np.ndarray,
                           candidates: list[tuple[np.ndarray, np.ndarray]]
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Pick the (R (3, 3), T (3,)) candidate for which most points X1, X2 (N, 3) have z > 0
    and z' > 0 (Theorem I)."""
    best, best_count = None, -1
    for R, T in candidates:
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(T))):
            continue
        Z = relative_depths(X1, X2, R, T)
        count = int(np.sum((Z[:, 0] > 0) & (Z[:, 1] > 0)))
        if count > best_count:
            best, best_count = (R, T), count
    if best is None:
        raise InputError("no finite motion candidate: the essential matrix is degenerate")
    return best


#: |e9| of the data's E (||E|| = sqrt 2, the unconstrained least squares (2.10)) below which
#: Tsai-Huang's e9 = 1 normalisation is unreliable: (36) then fits an E that the data do not
#: support (T along the optical axis, or sideways T with rotation about Z), and T_z comes out ~0
#: whatever the truth.
SMALL_E9 = 0.01


def finish_baseline(name: str, x1: np.ndarray, x2: np.ndarray, X1: np.ndarray, X2: np.ndarray,
                    E: np.ndarray, R: np.ndarray, T: np.ndarray, alpha: float,
                    flags: tuple[str, ...] = ()) -> MotionResult:
    """Common tail of the baselines: sign E to ``[T]_x R`` and run steps 4-5 of Weng et al."""
    sign = 1.0 if np.sum(E * (skew(T) @ R)) >= 0 else -1.0
    return structure_from_motion(name, x1, x2, X1, X2, sign * E, R, T, alpha, sign_rule=False,
                                 flags=flags)


def estimate_motion_tsai_huang(x1_n: np.ndarray, x2_n: np.ndarray, alpha: float = 1e-9) -> MotionResult:
    """Tsai & Huang (1984): E by (36) with e9 = 1, R and T by Theorem I (15)-(24), the
    solution with positive depths.  x1_n, x2_n: (N, 2) calibrated coordinates.  -> MotionResult.

    e9 = 1 cannot represent an E with e9 = 0 (e.g. pure translation along the optical axis);
    that is the method's own limitation, flagged "small_e9" when the data's |e9| < SMALL_E9.
    """
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    E = solve_e_e9(X1, X2)
    t = translation_from_squares(E)
    Ra, Rb = rotations_theorem1(E)
    R, T = choose_positive_depths(X1, X2, [(Ra, t), (Ra, -t), (Rb, t), (Rb, -t)])
    flags = ("small_e9",) if abs(solve_e(X1, X2)[0][2, 2]) < SMALL_E9 else ()
    return finish_baseline("tsai-huang", x1, x2, X1, X2, E, R, T, alpha, flags)

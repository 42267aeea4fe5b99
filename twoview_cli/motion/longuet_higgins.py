"""The paper's "L-T" composite (Weng et al. 1989, Sec. V-A): T-hat by Tsai & Huang (1984),
R by Longuet-Higgins (1981), i.e. the W of (2.17) used directly, without fitting a rotation."""

from .linalg import check_correspondences, homogeneous
from .tsai_huang1984 import (choose_positive_depths, finish_baseline, solve_e_e9,
                             translation_from_ratios)
from .weng1989 import w_matrix


def estimate_motion_lt(x1_n, x2_n, alpha=1e-9):
    """L-T algorithm: E by (36) with e9 = 1, T-hat by Tsai-Huang's ratio formula, R = W(+-E, T)
    of Longuet-Higgins, the sign combination with positive depths.

    x1_n, x2_n: (N, 2) calibrated coordinates.  -> MotionResult whose R is in general *not*
    orthonormal under noise (that is the method).
    """
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    E = solve_e_e9(X1, X2)
    t = translation_from_ratios(E)
    Ra, Rb = w_matrix(E, t), w_matrix(-E, t)
    R, T = choose_positive_depths(X1, X2, [(Ra, t), (Ra, -t), (Rb, t), (Rb, -t)])
    return finish_baseline("lt", x1, x2, X1, X2, E, R, T, alpha)

"""The paper's "L-T" composite (Weng et al. 1989, Sec. V-A): T-hat by Tsai & Huang (1984),
R by Longuet-Higgins (1981), i.e. the W of (2.17) used directly, without fitting a rotation."""

import numpy as np

from .linalg import check_correspondences, homogeneous
from .quaternion import fit_rotation
from .result import LTSolution, MotionResult
from .tsai_huang1984 import (choose_positive_depths, finish_baseline, solve_e_e9,
                             translation_from_ratios)
from .weng1989 import w_matrix


def lt_solution(x1_n: np.ndarray, x2_n: np.ndarray) -> LTSolution:
    """L-T algorithm: E by (36) with e9 = 1, T-hat by Tsai-Huang's ratio formula, W(+-E, T) of
    Longuet-Higgins (2.17), the sign combination with positive depths.

    x1_n, x2_n: (N, 2) calibrated coordinates.  -> LTSolution whose W is in general *not*
    orthonormal under noise (that is the method).
    """
    x1, x2 = check_correspondences(x1_n, x2_n)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    E = solve_e_e9(X1, X2)
    t = translation_from_ratios(E)
    Wa, Wb = w_matrix(E, t), w_matrix(-E, t)
    W, T = choose_positive_depths(X1, X2, [(Wa, t), (Wa, -t), (Wb, t), (Wb, -t)])
    return LTSolution(E=E, W=W, T=T)


def motion_from_lt(x1_n: np.ndarray, x2_n: np.ndarray, solution: LTSolution,
                   alpha: float = 1e-9) -> MotionResult:
    """Pose and structure of an L-T solution: R is the rotation nearest to W ((2.18) with
    C = I, D = W), flagged "rotation_from_nearest", since W itself is not a rotation; depths
    by (2.24)-(2.25) with that R.  -> MotionResult (algorithm "lt")."""
    x1, x2 = check_correspondences(x1_n, x2_n)
    R, _, _, _ = fit_rotation(np.eye(3), solution.W)
    return finish_baseline("lt", x1, x2, homogeneous(x1), homogeneous(x2), solution.E, R,
                           solution.T, alpha, ("rotation_from_nearest",))


def estimate_motion_lt(x1_n: np.ndarray, x2_n: np.ndarray, alpha: float = 1e-9) -> MotionResult:
    """:func:`lt_solution` then :func:`motion_from_lt`.  -> MotionResult."""
    return motion_from_lt(x1_n, x2_n, lt_solution(x1_n, x2_n), alpha)

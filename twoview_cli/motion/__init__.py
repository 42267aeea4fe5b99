"""The papers' algorithms, pure numpy: nothing here knows about images, files or click."""

from .estimators import ESTIMATORS, Estimator
from .longuet_higgins import estimate_motion_lt, lt_solution
from .result import LinearSolution, LTSolution, MotionResult
from .tsai_huang1984 import estimate_motion_tsai_huang
from .weng1989 import ROTATION_METHODS, estimate_motion, linear_solution, motion_from_linear

#: name -> function (x1_n, x2_n) -> MotionResult, for callers that need the pose alone.
ALGORITHMS = {
    "weng": estimate_motion,
    "tsai-huang": estimate_motion_tsai_huang,
    "lt": estimate_motion_lt,
}

__all__ = ["MotionResult", "LinearSolution", "LTSolution", "Estimator", "ESTIMATORS",
           "estimate_motion", "linear_solution", "motion_from_linear", "estimate_motion_tsai_huang",
           "estimate_motion_lt", "lt_solution", "ALGORITHMS", "ROTATION_METHODS"]

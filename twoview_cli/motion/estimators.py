"""The estimators the pipeline can run, as records: what each returns and offers, so callers
never test an algorithm's name.

``solve(x1_n, x2_n, alpha, rotation_method)`` -> (MotionResult, internals): the internals are a
LinearSolution for Weng et al. (which Section III's covariance takes), an LTSolution for L-T,
None for Tsai-Huang.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .longuet_higgins import lt_solution, motion_from_lt
from .result import MotionResult
from .tsai_huang1984 import estimate_motion_tsai_huang
from .weng1989 import linear_solution, motion_from_linear


@dataclass(frozen=True)
class Estimator:
    """One motion algorithm.

    name: the ``--algorithm`` value.  rotation: how R is obtained, as reported (None: the
    ``--rotation-method`` option applies).  solve: see the module docstring.  refinable: its
    solution may start the Sampson refinement.  Error estimates exist when solve returns a
    LinearSolution (Section III).
    """

    name: str
    rotation: str | None
    solve: Callable[[np.ndarray, np.ndarray, float, str], tuple[MotionResult, Any]]
    refinable: bool


def _weng(x1_n, x2_n, alpha, rotation_method):
    s = linear_solution(x1_n, x2_n, rotation_method)
    return motion_from_linear(x1_n, x2_n, s, alpha), s


def _tsai_huang(x1_n, x2_n, alpha, rotation_method):
    return estimate_motion_tsai_huang(x1_n, x2_n, alpha), None


def _lt(x1_n, x2_n, alpha, rotation_method):
    s = lt_solution(x1_n, x2_n)
    return motion_from_lt(x1_n, x2_n, s, alpha), s


ESTIMATORS: dict[str, Estimator] = {e.name: e for e in (
    Estimator(name="weng", rotation=None, solve=_weng, refinable=True),
    Estimator(name="tsai-huang", rotation="svd", solve=_tsai_huang, refinable=False),
    Estimator(name="lt", rotation="nearest rotation to W", solve=_lt, refinable=False),
)}

import numpy as np
import pytest

from twoview_cli.metrics import rel_err_E, rel_err_R, rel_err_T  # noqa: F401 (rel_err_E: shared)
from twoview_cli.synthetic import make_scene


def actual_errors(result, scene) -> tuple[float, float, float]:
    """(E, T-hat, R) relative errors of Sec. V of a MotionResult against a Scene's truth."""
    return (rel_err_E(result.E, scene.E), rel_err_T(result.T, scene.T), rel_err_R(result.R, scene.R))


@pytest.fixture
def scene12():
    return make_scene(12, rounding=False, rng=np.random.default_rng(12))

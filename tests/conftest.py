import numpy as np
import pytest

from twoview_cli.metrics import actual_errors, rel_err_E  # noqa: F401 (shared by the tests)
from twoview_cli.synthetic import make_scene


@pytest.fixture
def scene12():
    return make_scene(12, rounding=False, rng=np.random.default_rng(12))

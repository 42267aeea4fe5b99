import numpy as np
import pytest

from twoview_cli.synthetic import make_scene


def rel_err_E(E_est, E_true):
    """Relative error of E up to the sign the maths leaves free: ||E - E_true|| / ||E_true||."""
    s = 1.0 if np.sum(E_est * E_true) >= 0 else -1.0
    return np.linalg.norm(s * E_est - E_true) / np.linalg.norm(E_true)


def actual_errors(result, scene):
    """(E, T-hat, R) relative errors of the paper's Section V against the scene's truth."""
    t = scene.T / np.linalg.norm(scene.T)
    return (rel_err_E(result.E, scene.E), np.linalg.norm(result.T - t),
            np.linalg.norm(result.R - scene.R) / np.sqrt(3))


@pytest.fixture
def scene12():
    return make_scene(12, rounding=False, rng=np.random.default_rng(12))

"""The angular error metrics (metrics.py): exact at tiny angles and at every other angle."""

import numpy as np
import pytest

from twoview_cli.metrics import rotation_angle, rotation_error_deg, translation_error_deg
from twoview_cli.motion.linalg import rotation_exp


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


class TestRotationErrorDeg:
    @pytest.mark.parametrize("angle", [1e-8, 1e-5, 0.3, 2.0, np.pi - 1e-6])
    def test_recovers_the_angle(self, angle):
        rng = np.random.default_rng(1)
        R_gt = rotation_exp(_unit(rng) * 0.7)
        R_est = rotation_exp(_unit(rng) * angle) @ R_gt
        # double precision carries R's entries to ~1e-16: relative 1e-6 at 1e-8 rad
        assert rotation_error_deg(R_est, R_gt) == pytest.approx(np.degrees(angle), rel=1e-6)

    def test_identity_is_zero(self):
        assert rotation_angle(np.eye(3)) == 0.0


class TestTranslationErrorDeg:
    @pytest.mark.parametrize("angle", [1e-8, 1e-5, 0.3, 2.0, np.pi - 1e-8])
    def test_recovers_the_angle(self, angle):
        rng = np.random.default_rng(2)
        a = _unit(rng)
        n = np.cross(a, _unit(rng))
        n /= np.linalg.norm(n)
        b = np.cos(angle) * a + np.sin(angle) * np.cross(n, a)     # a turned by angle about n
        assert translation_error_deg(3.0 * b, a) == pytest.approx(np.degrees(angle), rel=1e-6)

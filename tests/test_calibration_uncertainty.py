"""dx_n/dk of the undistortion: analytic (no distortion) against central differences."""

import numpy as np

from twoview_cli.calibration.uncertainty import (calibration_inputs, intrinsics, undistort_jacobian,
                                                 with_intrinsics)
from twoview_cli.calibration import Calibration


def camera(dist):
    K = np.array([[900.0, 0, 640.0], [0, 910.0, 360.0], [0, 0, 1]])
    return Calibration(K, np.asarray(dist, float), 1280, 720)


def central(cal, x_px, j, h):
    k = intrinsics(cal)
    kp, km = k.copy(), k.copy()
    kp[j] += h
    km[j] -= h
    return (with_intrinsics(cal, kp).undistort(x_px) - with_intrinsics(cal, km).undistort(x_px)) / (2 * h)


class TestUndistortJacobian:
    def test_analytic_matches_differences(self):
        cal = camera(np.zeros(5))
        x = np.random.default_rng(0).uniform([0, 0], [1280, 720], size=(50, 2))
        d = undistort_jacobian(cal, x, 4)
        for j in range(4):
            assert np.abs(d[:, :, j] - central(cal, x, j, 1e-3)).max() < 1e-9

    def test_with_distortion_moves_with_k1(self):
        cal = camera([-0.2, 0.05, 0, 0, 0])
        x = np.array([[100.0, 100.0], [640.0, 360.0]])
        d = undistort_jacobian(cal, x, 5)
        assert abs(d[1, :, 4]).max() < 1e-9             # the principal point does not move with k1
        assert abs(d[0, :, 4]).max() > 1e-3

    def test_shared_calibration_moves_both_images(self):
        cal = camera(np.zeros(5))
        x = np.random.default_rng(1).uniform([0, 0], [1280, 720], size=(10, 2))
        d1, d2, cov = calibration_inputs(cal, cal, np.array([2.0, 2.0, 1.0, 1.0]), None, x, x)
        assert d1.shape == d2.shape == (10, 2, 4) and np.allclose(np.diag(cov), [4, 4, 1, 1])
        d1, d2, cov = calibration_inputs(cal, cal, np.ones(4), np.ones(4), x, x)
        assert d1.shape == (10, 2, 8) and not d1[:, :, 4:].any() and not d2[:, :, :4].any()


class TestPipelineShares:
    def test_calib_std_adds_its_share(self):
        from pathlib import Path

        from twoview_cli.calibration import read_calibration
        from twoview_cli.pipeline import run_pair
        from twoview_cli.report import build_report
        from twoview_cli.run_options import RunOptions
        root = Path(__file__).resolve().parents[1]
        cal = read_calibration(root / "calib/fountain-P11.yaml")
        imgs = root / "samples/fountain-P11/0004.jpg", root / "samples/fountain-P11/0005.jpg"
        r = run_pair(*imgs, cal, options=RunOptions(crosscheck=False, calib_std=(2.0, 2.0, 2.0, 2.0)))
        n, c, t = r.noise_errors, r.calibration_errors, r.errors
        assert c is not None and c.rotation_std_deg > 0
        assert abs(t.rotation_std_deg ** 2 - n.rotation_std_deg ** 2 - c.rotation_std_deg ** 2) < 1e-12
        shares = build_report(r)["estimated_errors"]["shares"]
        assert shares["calibration"]["rotation_std_deg"] == c.rotation_std_deg
        plain = run_pair(*imgs, cal, options=RunOptions(crosscheck=False))
        assert plain.calibration_errors is None
        assert plain.errors.rotation_std_deg == n.rotation_std_deg

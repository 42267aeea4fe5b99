"""motion/self_calibration.py: the focal length that makes a homography a rotation, and the
configuration verdicts that rest on it, on synthetic rotations with a wrong K and on the real
tripod panoramas of ../shared/data through ``twoview run`` (CliRunner)."""

import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from planar_scenes import F_PX, make_pixel_scene

from twoview_cli.calibration import read_calibration
from twoview_cli.cli.main import cli
from twoview_cli.configuration import ConfigurationOptions, classify
from twoview_cli.correspondences import essential_inliers
from twoview_cli.motion.self_calibration import (focal_scale_for_rotation, rescaled,
                                                 rotation_spread)
from twoview_cli.synthetic import rotation_matrix

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
SONY = DATA / "panorama-sony-a6300"
GRAIL = DATA / "panorama-grail" / "images"


class TestFocalScaleForRotation:
    @pytest.mark.parametrize("axis, angle, g", [((0.2, 1.0, 0.1), 15.0, 1 / 0.7),
                                                ((1.0, 0.0, 0.3), 5.0, 0.8),
                                                ((0.1, 1.0, 0.0), 1.0, 1.2)])
    def test_noise_free_recovery(self, axis, angle, g):
        G = np.diag([g, g, 1.0])
        H = -2.5 * G @ rotation_matrix(axis, angle) @ np.linalg.inv(G)    # any scale and sign
        got = focal_scale_for_rotation(H)
        assert abs(got - g) < 1e-9 * g
        assert rotation_spread(rescaled(H, got)) < 1e-9
        assert rotation_spread(H) > 1e-3           # it was no rotation under the wrong focal

    def test_rotation_about_the_optical_axis_does_not_determine_it(self):
        G = np.diag([1.3, 1.3, 1.0])
        H = G @ rotation_matrix((0, 0, 1), 10.0) @ np.linalg.inv(G)
        assert np.isnan(focal_scale_for_rotation(H))

    def test_a_plane_is_no_rotation_under_any_focal(self):
        n = np.array([0.2, -0.1, 1.0])
        H = rotation_matrix((0.3, 1.0, 0.0), 8.0) + np.outer([0.4, 0.1, 0.05], n / np.linalg.norm(n)) / 3.0
        g = focal_scale_for_rotation(H)
        assert not np.isfinite(g) or rotation_spread(rescaled(H, g)) > 0.01


def _rotation_scene(seed, g):
    """A pure rotation seen with a calibration whose focal is 1/g of the true one: the
    calibrated coordinates are g times the true ones (self_calibration.py, eq. (1))."""
    rng = np.random.default_rng(seed)
    s = make_pixel_scene(rng, "rotation", n=400, sigma_px=0.3,
                         R=rotation_matrix((0.2, 1.0, 0.1), 12.0))
    return s, s.x1_obs * g, s.x2_obs * g


class TestClassifyWithAWrongFocal:
    def test_a_rotation_under_a_low_focal_is_not_planar(self):
        s, x1, x2 = _rotation_scene(4, 1 / 0.7)          # the calibration says 0.7 f
        f_cal = 0.7 * F_PX
        e = essential_inliers(x1, x2, 1.0 / f_cal)
        ev = classify(x1, x2, e, 1.0 / f_cal, f_cal)
        assert ev.configuration == "pure_rotation" and ev.focal_mismatch
        assert ev.homography_parallax_px > ConfigurationOptions().min_parallax_px   # was "planar"
        # 0.3 px noise on 400 points over a 12 degree rotation: f to ~1 %
        assert ev.focal_for_rotation_px == pytest.approx(F_PX, rel=0.02)

    def test_the_right_focal_is_no_mismatch(self):
        s, x1, x2 = _rotation_scene(5, 1.0)
        e = essential_inliers(x1, x2, 1.0 / F_PX)
        ev = classify(x1, x2, e, 1.0 / F_PX, F_PX)
        assert ev.configuration == "pure_rotation" and not ev.focal_mismatch
        assert ev.focal_for_rotation_px == pytest.approx(F_PX, rel=0.02)


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


needs_data = pytest.mark.skipif(not SONY.exists() or not GRAIL.exists(),
                                reason="../shared/data panoramas not present")


def _write_calib(path, K, width, height):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", width)
    fs.write("image_height", height)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", np.zeros((1, 5)))
    fs.release()


@needs_data
class TestRealPanoramas:
    """The Sony panorama (EXIF focal 458.8 px; the homographies say ~487 px: 6 % apart, within
    the 10 % tolerance) and the grail panorama (no focal given)."""

    def _run(self, tmp_path, a, b, calib):
        r = run(["run", a, b, "--calib", calib, "--out", tmp_path / "out", "--json",
                 "--no-crosscheck"])
        return r, json.loads(r.stdout) if r.stdout.strip() else None

    def test_sony_with_its_calibration_is_a_rotation(self, tmp_path):
        r, rep = self._run(tmp_path, SONY / "images/DSC07327.JPG", SONY / "images/DSC07328.JPG",
                           SONY / "calib.yaml")
        assert r.exit_code == 0, r.output
        c = rep["configuration"]
        assert c["configuration"] == "pure_rotation" and not c["focal_mismatch"]
        assert abs(c["focal_for_rotation_px"] / 458.8 - 1) < 0.1

    def test_sony_with_a_focal_30_percent_low(self, tmp_path):
        cal = read_calibration(SONY / "calib.yaml")
        K = cal.K.copy()
        K[0, 0] *= 0.7
        K[1, 1] *= 0.7
        _write_calib(tmp_path / "low.yaml", K, cal.width, cal.height)
        r, rep = self._run(tmp_path, SONY / "images/DSC07327.JPG", SONY / "images/DSC07328.JPG",
                           tmp_path / "low.yaml")
        c = rep["configuration"]
        assert c["configuration"] == "pure_rotation" and c["focal_mismatch"]
        # the same focal as the homographies give under the right calibration (test above)
        assert abs(c["focal_for_rotation_px"] / 458.8 - 1) < 0.1
        assert r.exit_code == 3 and rep["estimated_errors"]["degenerate"]
        assert any("pure rotation if f ~" in w for w in rep["warnings"])

    @pytest.mark.parametrize("a, b", [("grail00", "grail01"),    # ratio > 0.94
                                      ("grail01", "grail02")])   # ratio in the band, E clean
    def test_grail_with_a_guessed_focal_is_noticed(self, tmp_path, a, b):
        K = np.array([[628.0, 0, 191.5], [0, 628.0, 255.5], [0, 0, 1]])
        _write_calib(tmp_path / "guess.yaml", K, 384, 512)
        r, rep = self._run(tmp_path, GRAIL / f"{a}.jpg", GRAIL / f"{b}.jpg",
                           tmp_path / "guess.yaml")
        c = rep["configuration"]
        assert c["configuration"] in ("pure_rotation", "near_planar") and c["focal_mismatch"]
        assert c["focal_for_rotation_px"] > 628 * 1.1
        assert r.exit_code == 3

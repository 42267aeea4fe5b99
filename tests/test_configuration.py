"""configuration.classify: general / planar / pure_rotation / degenerate, on synthetic scenes
at sigma = 0.5 px (rates over random scenes), at the near-planar boundary, on a real
fountain-P11 pair (general) and on semi-synthetic renders of a bundled photograph."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from planar_scenes import F_PX, make_pixel_scene, render_plane_pair

from twoview_cli.calibration import read_calibration
from twoview_cli.configuration import ConfigurationOptions, classify, describe
from twoview_cli.correspondences import essential_inliers
from twoview_cli.errors import InputError
from twoview_cli.metrics import rotation_error_deg
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions
from twoview_cli.synthetic import rotation_matrix

ROOT = Path(__file__).resolve().parents[1]
THRESHOLD_N = 1.0 / F_PX      # the pipeline's default 1 px


def _verdicts(seed, kind, n_scenes, off_plane=0.0, **kw):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_scenes):
        sc = make_pixel_scene(rng, kind, n=300, sigma_px=0.5, off_plane=off_plane,
                              outliers=0.05, **kw)
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        out.append(classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX, seed=0).configuration)
    return out


class TestClassifyRates:
    """At least 99 % right at sigma = 0.5 px, 5 % outliers, 1 px threshold."""

    def test_planar_scenes(self):
        v = _verdicts(100, "planar", 150)
        assert v.count("planar") >= 0.99 * len(v)

    def test_pure_rotations(self):
        v = _verdicts(101, "rotation", 150)
        assert v.count("pure_rotation") >= 0.99 * len(v)

    def test_general_scenes(self):
        v = _verdicts(102, "general", 150)
        assert v.count("general") >= 0.99 * len(v)

    def test_twenty_percent_off_the_plane_is_never_planar(self):
        v = _verdicts(103, "planar", 300, off_plane=0.2)
        assert v.count("planar") == 0 and v.count("general") == len(v)


class TestClassifyBoundary:
    """Near-planar scenes: the off-plane part decides only when its parallax supports E."""

    def test_two_percent_off_the_plane_stays_planar(self):
        v = _verdicts(104, "planar", 60, off_plane=0.02)
        assert v.count("planar") == len(v)

    def test_fifteen_percent_off_the_plane_goes_general(self):
        v = _verdicts(111, "planar", 60, off_plane=0.15)
        assert v.count("general") >= 0.95 * len(v)

    def test_off_plane_points_without_parallax_stay_planar(self):
        # 30 % off the plane, but a 2 cm baseline at 10 m: parallax far below 1 px
        v = _verdicts(105, "planar", 40, off_plane=0.3, T=(0.002, 0.0, 0.0))
        assert "general" not in v

    def test_ratio_threshold_is_the_boundary(self):
        rng = np.random.default_rng(106)
        sc = make_pixel_scene(rng, "planar", n=400, sigma_px=0.5, off_plane=0.1)
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        ev = classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX)
        assert 0.8 < ev.h_e_ratio < 0.97
        below = ConfigurationOptions(max_h_inlier_ratio=ev.h_e_ratio - 1e-9)
        at = ConfigurationOptions(max_h_inlier_ratio=ev.h_e_ratio)
        assert classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX, options=below).configuration == "planar"
        assert classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX, options=at).configuration == "general"

    def test_parallax_threshold_separates_rotation_from_plane(self):
        rng = np.random.default_rng(107)
        sc = make_pixel_scene(rng, "planar", n=300, sigma_px=0.5)
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        ev = classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX)
        assert ev.configuration == "planar" and ev.homography_parallax_px > 1.0
        high = ConfigurationOptions(min_parallax_px=ev.homography_parallax_px * 1.01)
        assert classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX,
                        options=high).configuration == "pure_rotation"


    def test_a_rotation_under_another_focal_needs_an_off_axis_rotation(self):
        """A fronto-parallel plane, a sideways translation and a roll of 2 deg (0.99 deg off the
        optical axis): H is a rotation under a focal 2.4x the calibration's (parallax 0.98 px
        there, 5.2 px under the calibration), but so little rotation off the axis does not
        determine a focal: a plane, not a rotation (the rendered room of bench/README.md)."""
        rng = np.random.default_rng(5)
        sc = make_pixel_scene(rng, "planar", n=300, sigma_px=0.3, normal=(0, 0, 1),
                              R=rotation_matrix((0.05, 0.02, 1.0), 2.0), T=(0.8, 0.05, 0.0))
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        ev = classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX)
        o = ev.options
        assert ev.homography_parallax_px > o.min_parallax_px > ev.rotation_parallax_px
        assert 1 < ev.focal_for_rotation_px / F_PX < o.max_focal_factor
        assert ev.configuration == "planar" and not ev.focal_mismatch


class TestClassifyEvidence:
    def test_evidence_is_consistent_and_serialisable(self):
        sc = make_pixel_scene(np.random.default_rng(108), "planar", n=200, sigma_px=0.5)
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        ev = classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX)
        assert ev.n_E_inliers == e.sum() and ev.n_H_inliers == ev.homography_inliers.sum()
        assert not (ev.homography_inliers & ~e).any()
        assert ev.h_e_ratio == pytest.approx(ev.n_H_inliers / ev.n_E_inliers)
        assert ev.threshold_px == pytest.approx(1.0)
        d = json.loads(json.dumps(ev.to_dict()))
        assert d["configuration"] == "planar" and d["options"]["max_h_inlier_ratio"] == 0.94
        assert np.array(d["H"]).shape == (3, 3)
        assert describe(ev.to_dict()).startswith("planar (") and "> 0.94" in describe(ev.to_dict())

    def test_too_few_inliers_is_degenerate(self):
        sc = make_pixel_scene(np.random.default_rng(109), "general", n=10, sigma_px=0.5)
        ev = classify(sc.x1_obs, sc.x2_obs, np.ones(10, bool), THRESHOLD_N, F_PX)
        assert ev.configuration == "degenerate"

    def test_failed_essential_fit_leaves_the_homography(self):
        sc = make_pixel_scene(np.random.default_rng(112), "planar", n=200, sigma_px=0.5)
        ev = classify(sc.x1_obs, sc.x2_obs, np.zeros(200, bool), THRESHOLD_N, F_PX)
        assert ev.configuration == "planar" and ev.n_E_inliers == 0 and ev.n_H_inliers > 190

    def test_bad_input_is_rejected(self):
        sc = make_pixel_scene(np.random.default_rng(110), "general", n=30, sigma_px=0.5)
        with pytest.raises(InputError):
            classify(sc.x1_obs, sc.x2_obs, np.ones(29, bool), THRESHOLD_N, F_PX)
        with pytest.raises(InputError):
            classify(sc.x1_obs, sc.x2_obs, np.ones(30, bool), 0.0, F_PX)
        with pytest.raises(InputError):
            ConfigurationOptions(max_h_inlier_ratio=1.5)


class TestPipelineConfiguration:
    """End to end: run_pair decides the configuration itself and reports the right motion."""

    def test_real_fountain_pair_is_general(self):
        cal = read_calibration(ROOT / "calib/fountain-P11.yaml")
        r = run_pair(ROOT / "samples/fountain-P11/0004.jpg", ROOT / "samples/fountain-P11/0005.jpg",
                     cal, options=RunOptions(crosscheck=False))
        assert r.configuration.configuration == "general" and r.configuration.h_e_ratio < 0.8
        assert r.motion.algorithm == "weng+sampson" and r.linear_determined

    @pytest.mark.parametrize("T, kind", [((0.25, 0.03, 0.05), "planar"), ((0, 0, 0), "pure_rotation")])
    def test_rendered_plane_is_recovered(self, tmp_path, T, kind):
        cal = read_calibration(ROOT / "calib/fountain-P11.yaml")
        tex = cv2.imread(str(ROOT / "samples/fountain-P11/0004.jpg"), cv2.IMREAD_COLOR)
        cal = cal.scaled_to(tex.shape[1], tex.shape[0])
        R = rotation_matrix((0.2, 1.0, 0.1), 3.0)
        im1, im2 = render_plane_pair(tex, cal.K, R, np.asarray(T, float), (0.1, -0.2, 1.0), 3.0,
                                     noise=2.0, quality=90)
        cv2.imwrite(str(tmp_path / "1.png"), im1)
        cv2.imwrite(str(tmp_path / "2.png"), im2)
        r = run_pair(tmp_path / "1.png", tmp_path / "2.png", cal, options=RunOptions(crosscheck=False))
        assert r.configuration.configuration == kind
        assert rotation_error_deg(r.motion.R, R) < 0.05
        assert not r.linear_determined and not r.degenerate       # a valid result: exit 0
        assert rotation_error_deg(r.motion.R, R) < 3 * r.errors.rotation_std_deg + 0.01
        if kind == "planar":
            assert r.motion.T is not None and r.motion.points1 is not None
        else:
            assert r.motion.T is None and r.motion.depths is None

    def test_forced_general(self, tmp_path):
        cal = read_calibration(ROOT / "calib/fountain-P11.yaml")
        r = run_pair(ROOT / "samples/fountain-P11/0004.jpg", ROOT / "samples/fountain-P11/0005.jpg",
                     cal, options=RunOptions(crosscheck=False, configuration="general"))
        assert r.configuration is None and r.motion.algorithm == "weng+sampson"

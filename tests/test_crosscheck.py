"""The independent cross-check (twoview_cli/crosscheck/): SIFT matches in full-size pixels,
COLMAP's pose with COLMAP's camera (pixel origin, distortion), the check's covariance against
Monte Carlo, the chi-square rule, and fault injection on a real fountain pair."""

import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from twoview_cli import pipeline
from twoview_cli.calibration import Calibration, read_calibration
from twoview_cli.correspondences import find_correspondences
from twoview_cli.crosscheck import Matches, cross_check, matches_from_guidance, sift_matches
from twoview_cli.crosscheck.colmap_pose import colmap_relative_pose
from twoview_cli.crosscheck.homography_pose import PLANE, homography_check
from twoview_cli.crosscheck.matches import _to_full
from twoview_cli.crosscheck.rule import CHI2_LIMIT, FALSE_ALARM, compare
from twoview_cli.crosscheck.uncertainty import check_errors, pose_as_result
from twoview_cli.errors import InputError
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.motion.covariance import MotionCovariance
from twoview_cli.motion.linalg import rotation_exp
from twoview_cli.motion.refined_covariance import covariance_from_parameters
from twoview_cli.run_options import RunOptions

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"

K = np.array([[800.0, 0, 322.3], [0, 790.0, 236.8], [0, 0, 1]])
DIST = np.array([-0.12, 0.03, 0.001, -0.0008, 0.0])
R_TRUE = rotation_exp(np.radians([2.0, -6.0, 1.5]))
T_TRUE = np.array([0.9, 0.1, 0.2]) / np.linalg.norm([0.9, 0.1, 0.2])


def _views(P, t, sigma_px, rng):
    """Points P (n, 3) in camera 1 seen by camera 1 and by (R_TRUE, t), projected with
    distortion (OpenCV pixels, 640 x 480), plus isotropic noise of sigma_px.
    -> (Matches, Calibration)."""
    def project(R, t):
        x, _ = cv2.projectPoints(P, cv2.Rodrigues(R)[0], t, K, DIST)
        return x.reshape(-1, 2) + rng.normal(0, sigma_px, (len(P), 2)) * (sigma_px > 0)
    cal = Calibration(K=K, dist=DIST, width=640, height=480)
    return Matches(project(np.eye(3), np.zeros(3)), project(R_TRUE, t), "synthetic", 640, 0), cal


def scene(n, sigma_px, rng):
    """Points in front of both cameras (_views).  -> (Matches, Calibration)."""
    P = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(4, 8, n)])
    return _views(P, T_TRUE, sigma_px, rng)


def plane_scene(n, sigma_px, rng, rotation=False):
    """As scene, the points on the plane 0.2 x + 0.1 y + z = 6 (or T = 0: a pure rotation)."""
    u = np.column_stack([rng.uniform(-0.35, 0.35, n), rng.uniform(-0.28, 0.28, n)])
    z = 6.0 / (0.2 * u[:, 0] + 0.1 * u[:, 1] + 1.0)
    return _views(np.column_stack([u * z[:, None], z]), np.zeros(3) if rotation else T_TRUE,
                  sigma_px, rng)


class TestMatches:
    def test_reduced_pixel_centres_map_to_block_centres(self):
        # a copy reduced by 2: its pixel 0 covers full pixels 0 and 1, centre 0.5
        x = _to_full(np.array([[0.0, 0.0], [3.0, 1.0]]), (50, 100), (100, 200))
        assert np.allclose(x, [[0.5, 0.5], [6.5, 2.5]])

    def test_shape_is_checked(self):
        with pytest.raises(InputError, match=r"\(N, 2\)"):
            Matches(np.zeros((3, 3)), np.zeros((3, 2)), "sift", 640, 0)

    def test_matches_of_a_known_warp_are_in_full_size_pixels(self):
        g1 = cv2.imread(str(SAMPLES / "0004.jpg"), cv2.IMREAD_GRAYSCALE)
        A = np.array([[0.9, 0.0, 60.0], [0.0, 0.9, 40.0]])
        g2 = cv2.warpAffine(g1, A, (g1.shape[1], g1.shape[0]))
        m = sift_matches(g1, g2, 640, 2000)
        assert m.side_px == 640 and len(m.x1_px) > 300
        err = np.linalg.norm(m.x2_px - (m.x1_px @ A[:, :2].T + A[:, 2]), axis=1)
        # SIFT at 640 of 1536 px: ~0.2 px there, ~0.5 px here; outliers are few
        assert np.median(err) < 0.6 and np.mean(err < 2.0) > 0.9

    def test_guidance_matches_are_in_full_size_pixels(self):
        g1 = cv2.imread(str(SAMPLES / "0004.jpg"), cv2.IMREAD_GRAYSCALE)
        g2 = cv2.warpAffine(g1, np.array([[1.0, 0, 12.0], [0, 1.0, -7.0]]), (g1.shape[1], g1.shape[0]))
        corr = find_correspondences(g1, g2, grid=(16, 12), max_side=768)   # guidance on a 768 copy
        m = matches_from_guidance(corr.guidance, 640, g1.shape[1])
        assert m is not None and m.side_px == 640
        assert np.allclose(np.median(m.x2_px - m.x1_px, axis=0), [12.0, -7.0], atol=0.3)
        assert matches_from_guidance(corr.guidance, 641, g1.shape[1]) is None          # found on a smaller copy
        every = matches_from_guidance(corr.guidance, 640, g1.shape[1], mutual=False)
        assert m.method == "sift+mutual" and every.method == "sift"
        assert len(every.x1_px) == len(corr.guidance.sift1_px) > len(m.x1_px) > 0.8 * len(every.x1_px)


class TestColmapRelativePose:
    def test_noise_free_with_distortion(self):
        m, cal = scene(200, 0.0, np.random.default_rng(3))
        p = colmap_relative_pose(m, cal, cal, 1.0)
        assert p.camera_models == ("OPENCV", "OPENCV") and p.inliers.all()
        # noise-free: COLMAP's pixel origin (+0.5) and distortion must be exact
        assert rotation_error_deg(p.R, R_TRUE) < 1e-5 and translation_error_deg(p.T, T_TRUE) < 1e-4

    def test_too_few_matches(self):
        m, cal = scene(4, 0.0, np.random.default_rng(4))
        assert colmap_relative_pose(m, cal, cal, 1.0) is None


class TestCheckErrors:
    def test_covariance_against_monte_carlo(self):
        # 80 trials: the RMS of a 3-dof error is estimated to ~ 1/sqrt(2 * 3 * 80) = 4.6%;
        # the limits (0.8, 1.25) are > 4 of those from 1
        rng = np.random.default_rng(5)
        sigma = 0.25                    # RANSAC threshold 1 px = 4 sigma: no truncation
        rot, tra, pred_r, pred_t, sig = [], [], [], [], []
        for _ in range(80):
            m, cal = scene(300, sigma, rng)
            p = colmap_relative_pose(m, cal, cal, 1.0)
            e = check_errors(p, m, cal, cal)
            rot.append(np.radians(rotation_error_deg(p.R, R_TRUE)) ** 2)
            tra.append(np.radians(translation_error_deg(p.T, T_TRUE)) ** 2)
            pred_r.append(np.radians(e.covariance.rotation_std_deg) ** 2)
            pred_t.append(np.radians(e.covariance.translation_direction_std_deg) ** 2)
            sig.append(e.sigma_px)
        assert 0.8 < np.sqrt(np.mean(rot) / np.mean(pred_r)) < 1.25
        assert 0.8 < np.sqrt(np.mean(tra) / np.mean(pred_t)) < 1.25
        # sigma_px: mean focal length 795 px; sd of one estimate ~ sigma / sqrt(2 * 300) = 4%
        assert np.median(sig) == pytest.approx(sigma, rel=0.1)


    def test_correlated_noise_is_widened_as_it_moves_the_pose(self):
        """Image 2's points share one offset per 48 px cell (0.25 px) on top of 0.03 px: the
        residuals' correlation inflation (median ~2.8 here) widens the check's covariance to
        what Monte Carlo gives, where sigma alone is 1.5-1.8x too small.  60 trials: the RMS
        of a 3-dof error to ~5 %; the limits are 4 of those from the measured 0.91 / 1.52."""
        rng = np.random.default_rng(8)
        err, pred, infl = [], [], []
        for _ in range(60):
            m, cal = scene(300, 0.03, rng)
            cell = (m.x2_px[:, 0] // 48).astype(int) * 1000 + (m.x2_px[:, 1] // 48).astype(int)
            _, which = np.unique(cell, return_inverse=True)
            m = replace(m, x2_px=m.x2_px + rng.normal(0, 0.25, (which.max() + 1, 2))[which])
            p = colmap_relative_pose(m, cal, cal, 1.0)
            e = check_errors(p, m, cal, cal)
            err.append(np.radians(rotation_error_deg(p.R, R_TRUE)) ** 2)
            pred.append(np.radians(e.covariance.rotation_std_deg) ** 2)
            infl.append(e.correlation_inflation)
        err, pred, infl = map(np.asarray, (err, pred, infl))
        assert 0.7 < np.sqrt(err.mean() / pred.mean()) < 1.15
        assert np.sqrt(err.mean() / (pred / infl).mean()) > 1.2


class TestHomographyCheck:
    def test_noise_free_plane_and_rotation_with_distortion(self):
        m, cal = plane_scene(200, 0.0, np.random.default_rng(11))
        p, e = homography_check(m, cal, cal, 1.0, rotation=False)
        assert p.inliers.all() and e.n == 200
        assert rotation_error_deg(p.R, R_TRUE) < 1e-6 and translation_error_deg(p.T, T_TRUE) < 1e-5
        m, cal = plane_scene(200, 0.0, np.random.default_rng(12), rotation=True)
        p, _ = homography_check(m, cal, cal, 1.0, rotation=True)
        assert p.T is None and rotation_error_deg(p.R, R_TRUE) < 1e-6

    def test_noise_free_plane_seen_by_two_cameras(self):
        """A stereo pair: camera 2 with its own K and distortion (x2 projected with them)."""
        K2 = np.array([[760.0, 0, 330.0], [0, 765.0, 245.0], [0, 0, 1]])
        D2 = np.array([0.08, -0.02, -0.0005, 0.0007, 0.0])
        m, cal = plane_scene(200, 0.0, np.random.default_rng(15))
        P = cv2.undistortPoints(m.x1_px.reshape(-1, 1, 2), K, DIST).reshape(-1, 2)
        u = np.column_stack([P, np.ones(len(P))])
        z = 6.0 / (u @ np.array([0.2, 0.1, 1.0]))
        x2, _ = cv2.projectPoints(u * z[:, None], cv2.Rodrigues(R_TRUE)[0], T_TRUE, K2, D2)
        cal2 = Calibration(K=K2, dist=D2, width=640, height=480)
        p, _ = homography_check(replace(m, x2_px=x2.reshape(-1, 2)), cal, cal2, 1.0, rotation=False)
        assert rotation_error_deg(p.R, R_TRUE) < 1e-6 and translation_error_deg(p.T, T_TRUE) < 1e-5

    def test_plane_covariance_against_monte_carlo(self):
        # 80 trials: the RMS of a 3-dof (2-dof) error to ~4.6 % (5.6 %); limits > 4 of those.
        # Threshold 3 px: the transfer distance carries both images' noise (0.35 px per
        # coordinate here), and at 1 px RANSAC's cut selects (measured 1.13 over 200 trials)
        rng = np.random.default_rng(13)
        rot, tra, pred_r, pred_t = [], [], [], []
        for _ in range(80):
            m, cal = plane_scene(300, 0.25, rng)
            p, e = homography_check(m, cal, cal, 3.0, rotation=False)
            rot.append(np.radians(rotation_error_deg(p.R, R_TRUE)) ** 2)
            tra.append(np.radians(translation_error_deg(p.T, T_TRUE)) ** 2)
            pred_r.append(np.radians(e.covariance.rotation_std_deg) ** 2)
            pred_t.append(np.radians(e.covariance.translation_direction_std_deg) ** 2)
        assert 0.8 < np.sqrt(np.mean(rot) / np.mean(pred_r)) < 1.25
        assert 0.78 < np.sqrt(np.mean(tra) / np.mean(pred_t)) < 1.25

    def test_too_few_matches(self):
        m, cal = plane_scene(5, 0.0, np.random.default_rng(14))
        assert homography_check(m, cal, cal, 1.0, rotation=False) == (None, None)

    def test_a_rendered_plane_is_checked_by_its_homography(self, tmp_path):
        """run_pair on a plane textured with the bundled 0004 (planar_scenes.render_plane_pair):
        the planar path, and the check's own homography agrees, translation compared (5 dof)."""
        from planar_scenes import render_plane_pair
        cal = read_calibration(CALIB)
        tex = cv2.imread(str(SAMPLES / "0004.jpg"), cv2.IMREAD_COLOR)
        cal = cal.scaled_to(tex.shape[1], tex.shape[0])
        R = rotation_exp(np.radians([0.5, 3.0, 0.3]))
        T = np.array([0.25, 0.03, 0.05])
        im1, im2 = render_plane_pair(tex, cal.K, R, T, (0.1, -0.2, 1.0), 3.0, 2.0, 90)
        for i, im in enumerate((im1, im2)):
            cv2.imwrite(str(tmp_path / f"{i}.png"), im)
        r = pipeline.run_pair(tmp_path / "0.png", tmp_path / "1.png", cal, options=RunOptions())
        x = r.crosscheck
        assert r.configuration.configuration == "planar" and x.geometry == PLANE
        assert x.dof == 5 and x.verdict == "agrees" and x.inliers > 100
        assert rotation_error_deg(cv2.Rodrigues(np.array(x.check_rotation_vector_rad))[0], R) < 0.3


class TestRepeatedPattern:
    def test_mutual_matches_keep_the_check_within_its_error_bars(self):
        """A chessboard before a room (planar_scenes.render_board_and_room, views left02,
        left03, left06 with the motions of bench_planar's room render): most ratio-test
        matches on the repeated squares are wrong and COLMAP's pose on them is 3.9-6 of its
        own std off on two of the three; on the mutual nearest neighbours, within 3 on all."""
        from planar_scenes import render_board_and_room
        from twoview_cli.crosscheck.check import check_pose
        from twoview_cli.synthetic import rotation_matrix
        c = read_calibration(ROOT / "calib" / "chessboard.yaml")
        cal = Calibration(c.K, np.zeros(5), c.width, c.height)
        rng = np.random.default_rng(0)
        views = sorted((ROOT / "calib" / "chessboard").glob("*.jpg"))[:6]
        z = {}
        for i, path in enumerate(views):
            R = rotation_matrix(rng.normal(size=3), rng.uniform(0.5, 3.0))
            T = np.array([rng.uniform(0.05, 0.15), *rng.normal(scale=0.02, size=2)])
            n = np.array([*rng.normal(scale=0.3, size=2), 1.0])
            im1, im2 = render_board_and_room(cv2.imread(str(path)), cal.K, R, T, n / np.linalg.norm(n), rng)
            if i not in (1, 2, 5):
                continue
            g1, g2 = (cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in (im1, im2))
            for mutual in (False, True):
                p = check_pose(g1, g2, cal, cal, matches=sift_matches(g1, g2, mutual=mutual))
                z[i, mutual] = rotation_error_deg(p.pose.R, R) / p.errors.covariance.rotation_std_deg
        assert all(z[i, True] < 3 for i in (1, 2, 5))
        assert sum(z[i, False] > 3 for i in (1, 2, 5)) >= 2


def _cov(std_r_deg, std_t_deg, R=np.eye(3), T=np.array([1.0, 0, 0])):
    """An isotropic MotionCovariance of (omega, T-hat tangent) with these stds."""
    p = np.diag(np.radians([std_r_deg] * 3 + [std_t_deg] * 2)) ** 2
    return covariance_from_parameters(pose_as_result(R, T), p)


def _motion(R, T):
    return pose_as_result(R, T)


RECORD = dict(tool="test", correspondences="synthetic", matches=100, inliers=90, sigma_px=0.3)


class TestCompare:
    def test_chi2_limits_are_the_quantiles(self):
        chi2 = pytest.importorskip("scipy.stats").chi2
        for dof, lim in CHI2_LIMIT.items():
            assert lim == pytest.approx(chi2.ppf(1 - FALSE_ALARM, dof), rel=1e-6)

    def test_statistic_of_a_known_difference(self):
        # a rotation of 0.1 deg about z, stds 0.03 and 0.04 deg per axis: chi2 = 0.1^2 / 0.05^2 = 4
        T = np.array([1.0, 0, 0])
        Rc = rotation_exp(np.radians([0, 0, 0.1]))
        x = compare(_motion(np.eye(3), T), _cov(0.03, 1.0), Rc, T, _cov(0.04, 1.0), True,
                    floor_deg=0.0, **RECORD)
        assert x.dof == 5 and x.chi2 == pytest.approx(4.0, rel=1e-6) and not x.disagrees
        assert x.rotation_diff_deg == pytest.approx(0.1, rel=1e-9)

    def test_above_the_per_angle_limit_always_disagrees(self):
        T = np.array([1.0, 0, 0])
        x = compare(_motion(np.eye(3), T), _cov(0.03, 0.1), np.eye(3), T, _cov(0.04, 0.1), True, **RECORD)
        lim = x.rotation_limit_deg
        for axis in np.eye(3):
            y = compare(_motion(np.eye(3), T), _cov(0.03, 0.1), rotation_exp(axis * np.radians(1.01 * lim)),
                        T, _cov(0.04, 0.1), True, **RECORD)
            assert y.disagrees and y.verdict == "disagrees"

    def test_inflation_widens_the_check(self):
        T = np.array([1.0, 0, 0])
        Rc = rotation_exp(np.radians([0, 0, 0.3]))
        args = (_motion(np.eye(3), T), _cov(0.03, 0.1), Rc, T, _cov(0.04, 0.1), True)
        assert compare(*args, **RECORD).disagrees and not compare(*args, inflation=3.0, **RECORD).disagrees

    def test_a_nan_covariance_disagrees(self):
        T = np.array([1.0, 0, 0])
        bad = _cov(0.03, 0.1)
        bad = MotionCovariance(**{**bad.__dict__, "cov_omega": np.full((3, 3), np.nan)})
        x = compare(_motion(np.eye(3), T), bad, np.eye(3), T, _cov(0.04, 0.1), True, **RECORD)
        assert x.disagrees and x.verdict == "not_finite"

    def test_a_nan_pose_disagrees_without_estimates(self):
        T = np.array([1.0, 0, 0])
        x = compare(_motion(np.eye(3), T), None, np.full((3, 3), np.nan), T, None, True, **RECORD)
        assert x.disagrees and x.verdict == "not_finite"
        d = x.to_dict()
        json.dumps(d, allow_nan=False)              # the report stays valid JSON
        assert d["rotation_diff_deg"] is None

    def test_no_pose_disagrees(self):
        x = compare(_motion(np.eye(3), np.array([1.0, 0, 0])), _cov(0.03, 0.1), None, None, None,
                    True, **RECORD)
        assert x.disagrees and x.verdict == "no_pose" and "no relative pose" in x.warning()

    def test_rotation_alone_without_translation(self):
        T = np.array([1.0, 0, 0])
        x = compare(_motion(np.eye(3), T), _cov(0.03, 0.1), np.eye(3), -T, _cov(0.04, 0.1), False, **RECORD)
        assert x.dof == 3 and x.translation_diff_deg is None and not x.disagrees


class TestVerdict:
    def test_translation_compared_only_where_the_check_determines_it(self):
        """A check whose own T-hat std exceeds 0.1 rad (5.7 deg) is compared in R alone."""
        from twoview_cli.crosscheck.check import CheckPose, verdict
        from twoview_cli.crosscheck.colmap_pose import ColmapPose
        from twoview_cli.crosscheck.uncertainty import CheckErrors
        T = np.array([1.0, 0, 0])
        Tc = rotation_exp(np.radians([0, 0, 3.0])) @ T            # 3 deg off in T-hat only
        for std_t, dof in ((1.0, 5), (10.0, 3)):
            ce = CheckErrors(covariance=_cov(0.05, std_t), sigma_px=0.2, correlation_inflation=1.0, n=90)
            check = CheckPose(ColmapPose(np.eye(3), Tc, np.ones(90, bool), ("PINHOLE",) * 2), ce,
                              dict(RECORD))
            x = verdict(check, _motion(np.eye(3), T), _cov(0.01, 0.05), True, inflation=1.0)
            assert x.dof == dof
        assert x.translation_diff_deg is None and not x.disagrees


class TestCrossCheck:
    def test_shares_matches_only_when_colmap_keeps_enough(self):
        g1 = cv2.imread(str(SAMPLES / "0004.jpg"), cv2.IMREAD_GRAYSCALE)
        g2 = cv2.imread(str(SAMPLES / "0005.jpg"), cv2.IMREAD_GRAYSCALE)
        cal = read_calibration(CALIB)
        R, T = relative_motion(load_ground_truth(SAMPLES / "cameras.json"), "0004.jpg", "0005.jpg")
        truth = pose_as_result(R, T / np.linalg.norm(T))
        m = sift_matches(g1, g2, 640, 2000)
        few = Matches(m.x1_px[:100], m.x2_px[:100], m.method, m.side_px, m.features)
        shared = cross_check(g1, g2, cal, cal, truth, None, True, matches=m)
        own = cross_check(g1, g2, cal, cal, truth, None, True, matches=few)
        assert shared.correspondences.startswith("SIFT (ratio test, mutual) at 640 px") and shared.inliers >= 150
        assert own.correspondences.startswith("SIFT (ratio test, mutual) at 1024 px") and own.inliers > 150
        # without twoview's error estimate the limit is 1 degree: the truth agrees
        assert not shared.disagrees and not own.disagrees and shared.chi2 is None


def _run(kind, monkeypatch):
    """run_pair on the bundled 0004-0005 with the flow's x2_px perturbed (the check's SIFT
    is not): "scale" 1% about the centre, "shear" vertical, 1 px at the left and right edges."""
    real = pipeline.pair_correspondences

    def perturbed(pair, *args, **kw):
        corr = real(pair, *args, **kw)
        w, h = pair.size2
        c = np.array([(w - 1) / 2, (h - 1) / 2])
        x = corr.x2_px
        x = c + 1.01 * (x - c) if kind == "scale" else x + np.column_stack(
            [0 * x[:, 0], (x[:, 0] - c[0]) / (w / 2)]) if kind == "shear" else x
        return replace(corr, x2_px=x)
    monkeypatch.setattr(pipeline, "pair_correspondences", perturbed)
    return pipeline.run_pair(SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", read_calibration(CALIB),
                             options=RunOptions())


class TestFaultInjection:
    def test_untouched_pair_agrees(self, monkeypatch):
        x = _run("none", monkeypatch).crosscheck
        assert x.verdict == "agrees" and x.correspondences.startswith("SIFT") and x.inliers > 100

    def test_scale_fault_disagrees(self, monkeypatch):
        r = _run("scale", monkeypatch)
        assert r.crosscheck.disagrees and any("cross-check" in w for w in r.warnings)

    def test_shear_fault_disagrees(self, monkeypatch):
        assert _run("shear", monkeypatch).crosscheck.disagrees

"""Homography-based motion: planar decomposition and refinement, pure rotation, their
Jacobians (finite differences) and first-order covariances (Monte Carlo, 15 %)."""

import cv2
import numpy as np
import pytest
from planar_scenes import F_PX, make_pixel_scene

from twoview_cli.errors import EstimationError, InputError
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.motion import planar as planar_mod
from twoview_cli.motion import pure_rotation as rot_mod
from twoview_cli.motion.homography import (coordinate_gradients, transfer_jacobian,
                                           transfer_residuals)
from twoview_cli.motion.linalg import homogeneous, rotation_log
from twoview_cli.motion.planar import planar_covariance, planar_motion, transfer_sigma
from twoview_cli.motion.pure_rotation import (rotation_covariance, rotation_from_homography,
                                              rotation_motion)
from twoview_cli.synthetic import rotation_matrix

R0 = rotation_matrix((0.2, 1.0, 0.1), 6.0)
T0 = np.array([1.2, 0.2, 0.3])
N0 = np.array([0.1, -0.2, 1.0])


def _plane(seed, n=300, sigma_px=0.0, R=R0, T=T0, normal=N0):
    return make_pixel_scene(np.random.default_rng(seed), "planar", n=n, sigma_px=sigma_px,
                            R=R, T=T, normal=normal)


def _dlt(x1, x2):
    H, _ = cv2.findHomography(x1, x2, 0)
    return H


def _fd_jacobian(X1, X2, params, h_of, retract, n_par, eps=1e-7):
    J = np.empty((len(X1), 4, n_par))
    for k in range(n_par):
        p = np.zeros(n_par)
        p[k] = eps
        a = transfer_residuals(X1, X2, h_of(retract(params, p)))
        b = transfer_residuals(X1, X2, h_of(retract(params, -p)))
        J[:, :, k] = (a - b) / (2 * eps)
    return J


def _mc_std(scene, solve, n_trials, s, rng, cov1=None):
    """Monte Carlo spread of (omega (3), T-hat (3) or nothing) around the noise-free fit."""
    base = solve(scene.x1, scene.x2)
    out = []
    for _ in range(n_trials):
        if cov1 is None:
            a = scene.x1 + rng.normal(0, s, scene.x1.shape)
        else:
            a = scene.x1 + np.einsum("nij,nj->ni", np.linalg.cholesky(cov1), rng.normal(size=scene.x1.shape))
        b = scene.x2 + rng.normal(0, s, scene.x2.shape)
        m = solve(a, b)
        row = [rotation_log(base.R.T @ m.R)]
        if hasattr(m, "T"):
            row.append(m.T - base.T)
        out.append(np.concatenate(row))
    return base, np.std(out, axis=0)


class TestTransferJacobian:
    def test_planar_parameters_match_finite_differences(self):
        sc = _plane(1, sigma_px=1.0)
        X1, X2 = homogeneous(sc.x1_obs), homogeneous(sc.x2_obs)
        m = planar_motion(sc.x1, sc.x2, _dlt(sc.x1, sc.x2))
        params = (m.R, m.T, m.m)
        J = transfer_jacobian(X1, X2, planar_mod._h_of(params), planar_mod._dh_of(params))
        Jn = _fd_jacobian(X1, X2, params, planar_mod._h_of, planar_mod._retract, 8)
        assert np.abs(J - Jn).max() <= 1e-6 * np.abs(J).max()

    def test_rotation_parameters_match_finite_differences(self):
        sc = make_pixel_scene(np.random.default_rng(2), "rotation", n=200, sigma_px=1.0)
        X1, X2 = homogeneous(sc.x1_obs), homogeneous(sc.x2_obs)
        J = transfer_jacobian(X1, X2, sc.R, rot_mod._dh_of(sc.R))
        Jn = _fd_jacobian(X1, X2, sc.R, lambda R: R, rot_mod._retract, 3)
        assert np.abs(J - Jn).max() <= 1e-6 * np.abs(J).max()

    def test_coordinate_gradients_match_finite_differences(self):
        sc = _plane(3, sigma_px=1.0)
        X1, X2 = homogeneous(sc.x1_obs), homogeneous(sc.x2_obs)
        H = _dlt(sc.x1, sc.x2)
        G, eps = coordinate_gradients(X1, X2, H), 1e-7
        for c in range(4):
            d = np.zeros((len(X1), 3))
            d[:, c % 2] = eps
            if c < 2:
                a, b = transfer_residuals(X1 + d, X2, H), transfer_residuals(X1 - d, X2, H)
            else:
                a, b = transfer_residuals(X1, X2 + d, H), transfer_residuals(X1, X2 - d, H)
            assert np.abs(G[:, :, c] - (a - b) / (2 * eps)).max() <= 1e-6


class TestPlanarMotion:
    def test_noise_free_plane_is_recovered_exactly(self):
        sc = _plane(4)
        m = planar_motion(sc.x1, sc.x2, _dlt(sc.x1, sc.x2))
        assert rotation_error_deg(m.R, sc.R) < 1e-9
        assert translation_error_deg(m.T, sc.T) < 1e-9
        assert np.linalg.norm(m.normal - sc.normal) < 1e-9
        z1 = sc.P1[:, 2] / np.linalg.norm(sc.T)
        z2 = (sc.P1 @ sc.R.T + sc.T)[:, 2] / np.linalg.norm(sc.T)
        np.testing.assert_allclose(m.depths, np.column_stack([z2, z1]), rtol=1e-9)
        assert m.n_front == len(sc.x1) and m.image_error < 1e-12

    def test_truth_is_the_choice_or_the_alternative(self):
        rng = np.random.default_rng(5)
        for _ in range(20):
            sc = make_pixel_scene(rng, "planar", n=150, sigma_px=0.0)
            m = planar_motion(sc.x1, sc.x2, _dlt(sc.x1, sc.x2))
            errs = [rotation_error_deg(m.R, sc.R)]
            if m.ambiguous:
                errs.append(rotation_error_deg(m.alternative_R, sc.R))
            assert min(errs) < 1e-6

    def test_homography_scale_and_sign_do_not_matter(self):
        sc = _plane(6)
        H = _dlt(sc.x1, sc.x2)
        a = planar_motion(sc.x1, sc.x2, H)
        b = planar_motion(sc.x1, sc.x2, -3.7 * H)
        assert rotation_error_deg(a.R, b.R) < 1e-9

    def test_unrefined_decomposition_is_close(self):
        sc = _plane(7, sigma_px=0.5)
        m = planar_motion(sc.x1_obs, sc.x2_obs, _dlt(sc.x1_obs, sc.x2_obs), refine=False)
        assert not m.refined and rotation_error_deg(m.R, sc.R) < 0.5

    def test_rotation_homography_has_no_plane(self):
        sc = make_pixel_scene(np.random.default_rng(8), "rotation", n=100, sigma_px=0.0)
        with pytest.raises(EstimationError):
            planar_motion(sc.x1, sc.x2, sc.R)

    def test_bad_homography_is_rejected(self):
        sc = _plane(9, n=20)
        with pytest.raises(InputError):
            planar_motion(sc.x1, sc.x2, np.eye(2))


class TestPlanarCovariance:
    def test_matches_monte_carlo(self):
        rng = np.random.default_rng(10)
        sc, s = _plane(10, n=300), 0.5 / F_PX
        base, mc = _mc_std(sc, lambda a, b: planar_motion(a, b, _dlt(a, b)), 400, s, rng)
        cov = planar_covariance(sc.x1, sc.x2, base, sigma=s)
        pred = np.sqrt(np.concatenate([np.diag(cov.cov_omega), np.diag(cov.cov_T)]))
        np.testing.assert_allclose(mc, pred, rtol=0.15)

    def test_per_point_covariances_match_monte_carlo(self):
        rng = np.random.default_rng(11)
        sc, s = _plane(11, n=300), 0.5 / F_PX
        scale = rng.uniform(0.5, 3.0, len(sc.x1))
        c1 = np.einsum("n,ij->nij", scale ** 2 * s ** 2, np.array([[1.0, 0.3], [0.3, 0.5]]))
        base, mc = _mc_std(sc, lambda a, b: planar_motion(a, b, _dlt(a, b)), 400, s, rng, cov1=c1)
        cov = planar_covariance(sc.x1, sc.x2, base, cov1=c1, cov2=s ** 2 * np.eye(2))
        pred = np.sqrt(np.concatenate([np.diag(cov.cov_omega), np.diag(cov.cov_T)]))
        np.testing.assert_allclose(mc, pred, rtol=0.15)

    def test_derived_standard_deviations(self):
        sc = _plane(12, n=200)
        m = planar_motion(sc.x1, sc.x2, _dlt(sc.x1, sc.x2))
        cov = planar_covariance(sc.x1, sc.x2, m, sigma=1e-3)
        assert cov.rotation_std_deg == pytest.approx(np.degrees(np.sqrt(np.trace(cov.cov_omega))))
        assert 0 < cov.rotation_angle_std_deg <= cov.rotation_std_deg
        assert cov.translation_direction_std_deg > 0 and cov.normal_std_deg > 0
        assert abs(cov.cov_T @ m.T).max() < 1e-12 * np.abs(cov.cov_T).max() + 1e-300


    def test_short_baseline_flags_the_translation(self):
        sc = _plane(17, n=200, T=(0.005, 0.0, 0.0), sigma_px=0.5)    # ~0.5 px of parallax
        m = planar_motion(sc.x1_obs, sc.x2_obs, _dlt(sc.x1_obs, sc.x2_obs))
        cov = planar_covariance(sc.x1_obs, sc.x2_obs, m, sigma=0.5 / F_PX)
        assert cov.translation_uncertain and not cov.degenerate
        big = _plane(17, n=200)
        m = planar_motion(big.x1, big.x2, _dlt(big.x1, big.x2))
        assert not planar_covariance(big.x1, big.x2, m, sigma=0.5 / F_PX).translation_uncertain


class TestTransferSigma:
    def test_recovers_the_noise_level(self):
        sc = _plane(13, n=600, sigma_px=0.5, R=rotation_matrix((0, 1, 0), 2.0), T=(0.4, 0.0, 0.0),
                    normal=(0, 0, 1))
        m = planar_motion(sc.x1_obs, sc.x2_obs, _dlt(sc.x1_obs, sc.x2_obs))
        assert transfer_sigma(m.residuals, 8) * F_PX == pytest.approx(0.5, rel=0.1)


class TestRotationMotion:
    def test_noise_free_rotation_is_recovered_exactly(self):
        sc = make_pixel_scene(np.random.default_rng(14), "rotation", n=200, sigma_px=0.0)
        m = rotation_motion(sc.x1, sc.x2, _dlt(sc.x1, sc.x2))
        assert rotation_error_deg(m.R, sc.R) < 1e-9 and m.image_error < 1e-12

    def test_infinite_homography_any_scale_and_sign(self):
        R = rotation_matrix((1, 2, 3), 20.0)
        assert rotation_error_deg(rotation_from_homography(-0.01 * R), R) < 1e-12

    def test_covariance_matches_monte_carlo(self):
        rng = np.random.default_rng(15)
        sc, s = make_pixel_scene(rng, "rotation", n=300, sigma_px=0.0), 0.5 / F_PX
        base, mc = _mc_std(sc, lambda a, b: rotation_motion(a, b, _dlt(a, b)), 400, s, rng)
        cov = rotation_covariance(sc.x1, sc.x2, base, sigma=s)
        np.testing.assert_allclose(mc, np.sqrt(np.diag(cov.cov_omega)), rtol=0.15)
        assert cov.cov_T is None and np.isnan(cov.translation_direction_std_deg)

    def test_one_ray_leaves_the_rotation_undetermined(self):
        sc = make_pixel_scene(np.random.default_rng(18), "rotation", n=1, sigma_px=0.0)
        x1, x2 = np.repeat(sc.x1, 5, axis=0), np.repeat(sc.x2, 5, axis=0)
        m = rotation_motion(x1, x2, sc.R, refine=False)
        cov = rotation_covariance(x1, x2, m, sigma=1e-3)
        assert cov.degenerate and np.isfinite(cov.cov_omega).all()

    def test_noise_model_is_required(self):
        sc = make_pixel_scene(np.random.default_rng(16), "rotation", n=50, sigma_px=0.0)
        m = rotation_motion(sc.x1, sc.x2, sc.R)
        with pytest.raises(InputError):
            rotation_covariance(sc.x1, sc.x2, m)


class TestUndecidedDecomposition:
    """planar.undecided: the plane's two decompositions, each facing both cameras, cannot be
    told apart from two views, and the result is degenerate (pipeline.is_degenerate)."""

    @staticmethod
    def _facings(H, x1):
        """Each decomposition with points in front: (R, min facing of its plane to both
        cameras), from OpenCV's decomposition, independently of planar.py's ranking."""
        H = H / np.linalg.svd(H, compute_uv=False)[1]
        _, Rs, ts, ns = cv2.decomposeHomographyMat(H, np.eye(3))
        X1 = homogeneous(x1)
        front = [np.sum((X1 @ n.ravel() > 0) & (X1 @ (R + np.outer(t, n))[2] > 0))
                 for R, t, n in zip(Rs, ts, ns)]
        return [(R, min(n.ravel()[2], (R @ n.ravel())[2])) for R, n, k in zip(Rs, ns, front)
                if k >= 0.99 * max(front)]

    def test_flag_follows_the_other_plane(self):
        from twoview_cli.motion.from_homography import motion_from_planar
        seen = set()
        for seed in range(40):
            rng = np.random.default_rng(seed)
            s = make_pixel_scene(rng, "planar", n=200, sigma_px=0.0, max_rotation_deg=20.0)
            H = s.R + np.outer(s.T, s.normal) / 10.0
            pm = planar_motion(s.x1, s.x2, H)
            if not pm.ambiguous:
                continue
            other = [f for R, f in self._facings(H, s.x1) if rotation_error_deg(R, pm.R) > 1e-6]
            assert len(other) == 1
            flag = planar_mod.undecided(pm)
            assert flag == (other[0] >= planar_mod.UNDECIDED_FACING)
            assert ("planar_undecided" in motion_from_planar(s.x1, s.x2, pm).flags) == flag
            seen.add(flag)
        assert seen == {True, False}                 # both cases occur among the 40 scenes

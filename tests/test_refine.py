"""Sampson refinement of the Section II solution and its first-order covariance."""

import numpy as np
import pytest

from twoview_cli.motion import estimate_motion, estimate_motion_lt
from twoview_cli.motion.linalg import homogeneous, rotation_exp, rotation_log, skew
from twoview_cli.motion.refine import (_retract, coordinate_gradients, pencil_starts, refine_motion,
                                       refine_rt, residual_jacobian, sampson_residuals, tangent_basis)
from twoview_cli.motion.refined_covariance import point_variances, refined_covariance
from twoview_cli.motion.robust import cauchy_weights, refine_motion_robust, robust_weights
from twoview_cli.synthetic import make_scene


def noisy(scene, sigma, rng):
    n = len(scene.x1_n)
    return (scene.x1_n + rng.normal(scale=sigma, size=(n, 2)),
            scene.x2_n + rng.normal(scale=sigma, size=(n, 2)))


def local_fit(x1, x2, weights=None):
    """(rotvec (3,), T (3,)): refine_rt from the linear solution alone.  The Monte Carlo
    checks of the covariance use it instead of refine_motion (which also runs LM from the
    pencil starts and keeps the lowest cost, 8x the time): the covariance under test is
    the first-order spread of the optimum around the truth, the one the linear start
    reaches at sigma = 1e-3; test_global_equals_local checks that refine_motion keeps that
    same optimum on such draws."""
    lin = estimate_motion(x1, x2)
    R, T, _, _ = refine_rt(homogeneous(x1), homogeneous(x2), lin.R, lin.T, weights=weights)
    return rotation_log(R), T


class TestRefineMotion:
    @pytest.mark.parametrize("seed", range(5))
    def test_noise_free_recovery(self, seed):
        s = make_scene(20, rounding=False, rng=np.random.default_rng(seed))
        r = refine_motion(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n))
        assert r.algorithm == "weng+sampson"
        assert np.abs(r.R - s.R).max() < 1e-9
        assert np.abs(r.T - s.T / np.linalg.norm(s.T)).max() < 1e-9
        assert np.allclose(r.depths, s.depths, rtol=1e-9)

    def test_lowers_the_sampson_cost_from_a_perturbed_start(self):
        rng = np.random.default_rng(3)
        s = make_scene(50, rounding=False, rng=rng)
        x1, x2 = noisy(s, 2e-3, rng)
        lin = estimate_motion(x1, x2)
        X1, X2 = homogeneous(x1), homogeneous(x2)
        ref = refine_motion(x1, x2, lin)
        c_lin = np.sum(sampson_residuals(X1, X2, skew(lin.T) @ lin.R) ** 2)
        c_ref = np.sum(sampson_residuals(X1, X2, skew(ref.T) @ ref.R) ** 2)
        assert c_ref < c_lin
        J, r = residual_jacobian(X1, X2, ref.R, ref.T)
        assert np.linalg.norm(J.T @ r) < 1e-6 * np.linalg.norm(J) * np.linalg.norm(r)   # stationary

    def test_more_accurate_than_linear(self):
        """Monte Carlo, Fig. 7/8 motion, 30 points, sigma = 1 pixel of 256."""
        rng = np.random.default_rng(4)
        err = np.zeros(2)
        for _ in range(200):
            s = make_scene(30, rounding=False, rng=rng)
            x1, x2 = noisy(s, 2 / 256, rng)
            lin = estimate_motion(x1, x2)
            ref = refine_motion(x1, x2, lin)
            t = s.T / np.linalg.norm(s.T)
            err += [np.linalg.norm(lin.T - t), np.linalg.norm(ref.T - t)]
        assert err[1] < 0.8 * err[0], err

    def test_any_start_reaches_the_same_optimum(self):
        """The refinement takes any pose (no algorithm test): from the L-T start on noisy data it
        reaches the optimum found from the Weng et al. start."""
        s = make_scene(40, rng=np.random.default_rng(1))
        a = refine_motion(s.x1_obs, s.x2_obs, estimate_motion(s.x1_obs, s.x2_obs))
        b = refine_motion(s.x1_obs, s.x2_obs, estimate_motion_lt(s.x1_obs, s.x2_obs))
        assert np.abs(a.R - b.R).max() < 1e-7 and np.abs(a.T - b.T).max() < 1e-7


class TestGlobalMinimum:
    """Few points (Fig. 7/8 motion, 13 points, sigma = p / sqrt 12): the linear solution can lie
    in the basin of a local minimum of the Sampson cost."""

    @staticmethod
    def draw(seed):
        rng = np.random.default_rng(seed)
        s = make_scene(13, rounding=False, rng=rng)
        x1, x2 = noisy(s, s.sigma, rng)
        return s, x1, x2, homogeneous(x1), homogeneous(x2)

    @pytest.mark.parametrize("seed", [451, 569])
    def test_escapes_a_local_minimum(self, seed):
        s, x1, x2, X1, X2 = self.draw(seed)
        lin = estimate_motion(x1, x2)
        *_, c_local = refine_rt(X1, X2, lin.R, lin.T)
        R_t, T_t, _, c_truth = refine_rt(X1, X2, s.R, s.T / np.linalg.norm(s.T))
        assert c_truth < (1 - 1e-3) * c_local          # the single start stops in a local minimum
        ref = refine_motion(x1, x2, lin)
        c_ref = np.sum(sampson_residuals(X1, X2, skew(ref.T) @ ref.R) ** 2)
        assert c_ref == pytest.approx(c_truth, rel=1e-8)
        assert np.abs(ref.R - R_t).max() < 1e-5 and np.abs(ref.T - T_t).max() < 1e-5
        J, r = residual_jacobian(X1, X2, ref.R, ref.T)
        assert np.linalg.norm(J.T @ r) < 1e-6 * np.linalg.norm(J) * np.linalg.norm(r)

    def test_noise_free_keeps_the_sign_of_t(self):
        """Exact data: every start's cost is rounding, so a pencil start that reached E with
        -T-hat (the same Sampson cost) could win; the sign is (2.23)'s after the choice.
        Before that, 7 of these 60 random scenes came back with T-hat reversed."""
        for seed in range(60):
            rng = np.random.default_rng(seed)
            s = make_scene(int(rng.integers(12, 200)), rng.normal(size=3), rng.uniform(2, 20),
                           rng.normal(size=3), rounding=False, rng=rng)
            lin = estimate_motion(s.x1_n, s.x2_n, alpha=1e-9)
            if lin.T is None:
                continue
            ref = refine_motion(s.x1_n, s.x2_n, lin, alpha=1e-9)
            t = s.T / np.linalg.norm(s.T)
            assert np.abs(ref.T - t).max() < 1e-9 and np.abs(ref.R - s.R).max() < 1e-9, seed
            assert "negative_depths" not in ref.flags, seed

    @pytest.mark.parametrize("seed", range(3))
    def test_pencil_starts_are_poses_and_hold_the_truth_without_noise(self, seed):
        s = make_scene(20, rounding=False, rng=np.random.default_rng(seed))
        starts = pencil_starts(homogeneous(s.x1_n), homogeneous(s.x2_n))
        assert 1 <= len(starts) <= 3
        for R, T in starts:
            assert np.abs(R @ R.T - np.eye(3)).max() < 1e-12 and np.linalg.det(R) > 0
            assert np.linalg.norm(T) == pytest.approx(1.0, abs=1e-12)
        t = s.T / np.linalg.norm(s.T)
        assert min(max(np.abs(R - s.R).max(), np.abs(T - t).max()) for R, T in starts) < 1e-9


class TestJacobians:
    @pytest.fixture
    def data(self):
        rng = np.random.default_rng(7)
        s = make_scene(25, rounding=False, rng=rng)
        x1, x2 = noisy(s, 1e-3, rng)
        return homogeneous(x1), homogeneous(x2), s.R, s.T / np.linalg.norm(s.T)

    def test_parameters(self, data):
        X1, X2, R, T = data
        J, _ = residual_jacobian(X1, X2, R, T)
        eps = 1e-7

        def r(p):
            R2, T2 = _retract(R, T, p)
            return sampson_residuals(X1, X2, skew(T2) @ R2)

        num = np.column_stack([(r(eps * e) - r(-eps * e)) / (2 * eps) for e in np.eye(5)])
        assert np.abs(J - num).max() < 1e-6 * np.abs(J).max()

    def test_coordinates(self, data):
        X1, X2, R, T = data
        E = skew(T) @ R
        g = coordinate_gradients(X1, X2, E)
        eps = 1e-7
        for k in range(4):
            d = [np.zeros_like(X1), np.zeros_like(X2)]
            d[k // 2][:, k % 2] = eps
            num = (sampson_residuals(X1 + d[0], X2 + d[1], E)
                   - sampson_residuals(X1 - d[0], X2 - d[1], E)) / (2 * eps)
            assert np.abs(g[:, k] - num).max() < 1e-6 * np.abs(g).max(), k


class TestRefinedCovariance:
    def test_matches_monte_carlo(self):
        """Frobenius distances of cov_rotvec (r = 2.19) and cov_T (r = 1.83) from 1500 fits
        (local_fit: LM from the linear start, the optimum refine_motion keeps; sizing: conftest): sigma = sqrt((1 + r) / N) = 0.046 / 0.043, the tolerance 0.15 is
        3.3 / 3.5 sigma; a 10 % std error (0.21) fails with power 91 % / 93 %; 95 % power
        at tau = 3 sigma needs N >= 489 (1 + r) = 1560 / 1380: N = 1500 kept.  T_rel, an RMS
        of a 2-dof quantity: sigma = 1 / sqrt(4 N) = 0.013, 0.15 is 11 sigma."""
        rng = np.random.default_rng(11)
        sigma, n = 1e-3, 40
        s = make_scene(n, rounding=False, rng=rng)
        ref = refine_motion(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n))
        c = refined_covariance(s.x1_n, s.x2_n, ref, sigma=sigma)
        rv, T = map(np.array, zip(*(local_fit(*noisy(s, sigma, rng)) for _ in range(1500))))
        emp_rv, emp_T = np.cov(rv.T), np.cov(T.T)
        assert np.linalg.norm(c.cov_rotvec - emp_rv) < 0.15 * np.linalg.norm(emp_rv)
        assert np.linalg.norm(c.cov_T - emp_T) < 0.15 * np.linalg.norm(emp_T)
        t = s.T / np.linalg.norm(s.T)
        assert c.T_rel == pytest.approx(np.sqrt(np.mean(np.sum((T - t) ** 2, 1))), rel=0.15)

    @pytest.mark.parametrize("weighted", [False, True])
    def test_global_equals_local(self, weighted):
        """On 20 draws of the Monte Carlo set-ups (n = 40, sigma = 1e-3 / the per-point noise
        and weights of TestWeightedRefinement), refine_motion's global search keeps the
        optimum that LM from the linear start reaches (local_fit), to the convergence
        tolerance: the cheaper fit measures the spread of the same estimator."""
        rng = np.random.default_rng(21)
        s = make_scene(40, rounding=False, rng=rng)
        sig = heteroscedastic(40, rng)[0] if weighted else np.full(40, 1e-3)
        w = 1.0 / sig ** 2 if weighted else None
        for _ in range(20):
            x1, x2 = (x + rng.normal(size=(40, 2)) * sig[:, None] for x in (s.x1_n, s.x2_n))
            m = refine_motion(x1, x2, estimate_motion(x1, x2), weights=w)
            rv, T = local_fit(x1, x2, w)
            assert np.abs(m.rotvec - rv).max() < 1e-7 and np.abs(m.T - T).max() < 1e-7

    def test_anisotropic_noise(self):
        s = make_scene(30, rounding=False, rng=np.random.default_rng(2))
        ref = refine_motion(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n))
        iso = refined_covariance(s.x1_n, s.x2_n, ref, sigma=1e-3)
        same = refined_covariance(s.x1_n, s.x2_n, ref, cov1=1e-6 * np.eye(2), cov2=1e-6 * np.eye(2))
        assert np.allclose(iso.cov_T, same.cov_T)
        more = refined_covariance(s.x1_n, s.x2_n, ref, cov1=np.diag([4e-6, 1e-6]), cov2=1e-6 * np.eye(2))
        assert np.trace(more.cov_T) > np.trace(iso.cov_T)


def heteroscedastic(n, rng):
    """Per-point isotropic noise std (N,) between 0.3 and 3 (x 1e-3), the same in both images,
    and its (N, 2, 2) covariances."""
    sig = 1e-3 * np.exp(rng.uniform(np.log(0.3), np.log(3.0), n))
    return sig, sig[:, None, None] ** 2 * np.eye(2)


class TestWeightedRefinement:
    @pytest.mark.parametrize("seed", range(3))
    def test_noise_free_recovery_with_any_weights(self, seed):
        rng = np.random.default_rng(seed)
        s = make_scene(20, rounding=False, rng=rng)
        w = rng.uniform(0.1, 10.0, 20)
        r = refine_motion(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n), weights=w)
        assert np.abs(r.R - s.R).max() < 1e-9
        assert np.abs(r.T - s.T / np.linalg.norm(s.T)).max() < 1e-9

    def test_unit_weights_are_the_unweighted_fit(self):
        rng = np.random.default_rng(5)
        s = make_scene(40, rounding=False, rng=rng)
        x1, x2 = noisy(s, 1e-3, rng)
        lin = estimate_motion(x1, x2)
        a, b = refine_motion(x1, x2, lin), refine_motion(x1, x2, lin, weights=np.ones(40))
        assert np.abs(a.R - b.R).max() < 1e-12 and np.abs(a.T - b.T).max() < 1e-12

    def test_weighted_stationarity(self):
        rng = np.random.default_rng(6)
        s = make_scene(50, rounding=False, rng=rng)
        x1, x2 = noisy(s, 2e-3, rng)
        w = rng.uniform(0.2, 5.0, 50)
        ref = refine_motion(x1, x2, estimate_motion(x1, x2), weights=w)
        J, r = residual_jacobian(homogeneous(x1), homogeneous(x2), ref.R, ref.T)
        Jw, rw = J * np.sqrt(w)[:, None], r * np.sqrt(w)
        assert np.linalg.norm(Jw.T @ rw) < 1e-6 * np.linalg.norm(Jw) * np.linalg.norm(rw)

    def test_weighted_covariance_matches_monte_carlo(self):
        """Per-point noise (std 0.3-3 x 1e-3), weights 1/s_i fixed at the true motion: the
        sandwich covariance against 1500 weighted refinements (local_fit); and the weighted (ML-like) fit
        is more precise than the unweighted one on this noise.  Sizing (conftest): r = 1.99 /
        1.77 for cov_rotvec / cov_T, sigma = 0.045 / 0.043, tolerance 0.15 = 3.3 / 3.5 sigma,
        power 91 % / 93 % against a 10 % std error; N >= 489 (1 + r) = 1460 / 1360."""
        rng = np.random.default_rng(12)
        n = 40
        s = make_scene(n, rounding=False, rng=rng)
        sig, cov = heteroscedastic(n, rng)
        X1, X2 = homogeneous(s.x1_n), homogeneous(s.x2_n)
        w = 1.0 / point_variances(coordinate_gradients(X1, X2, skew(s.T / np.linalg.norm(s.T)) @ s.R),
                                  cov, cov)
        ref = refine_motion(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n), weights=w)
        c = refined_covariance(s.x1_n, s.x2_n, ref, cov1=cov, cov2=cov, weights=w)
        plain = refined_covariance(s.x1_n, s.x2_n, ref, cov1=cov, cov2=cov)
        draws = ((s.x1_n + rng.normal(size=(n, 2)) * sig[:, None],
                  s.x2_n + rng.normal(size=(n, 2)) * sig[:, None]) for _ in range(1500))
        rv, T = zip(*(local_fit(x1, x2, w) for x1, x2 in draws))
        emp_rv, emp_T = np.cov(np.array(rv).T), np.cov(np.array(T).T)
        assert np.linalg.norm(c.cov_rotvec - emp_rv) < 0.15 * np.linalg.norm(emp_rv)
        assert np.linalg.norm(c.cov_T - emp_T) < 0.15 * np.linalg.norm(emp_T)
        assert np.trace(c.cov_T) < np.trace(plain.cov_T)      # Gauss-Markov: 1/s_i is optimal


class TestCauchyRefinement:
    def test_sandwich_covariance_matches_monte_carlo(self):
        """Gaussian noise, 60 points: refined_covariance with the final Cauchy weights held
        fixed (averaged over 200 draws: the weights depend on the draw) against the spread of
        1000 Cauchy fits (global_start=False: the unweighted start from the linear solution
        alone, the optimum the global search keeps at this noise, test_global_start_changes_
        nothing).  Holding the weights fixed drops the weights' own derivative (the
        bread should use rho''), a few per cent at c = 2 on Gaussian residuals.

        Sizing (conftest): cov_T has r = 1.39, so sigma = sqrt(2.39 / 1000) = 0.049 and the
        tolerance 0.15 is 3.1 sigma; a 10 % std error (0.21) fails with power 89 %.  95 %
        power at tau = 3 sigma would need N >= 489 x 2.39 = 1170 fits (+17 %, the suite's
        longest test); the few per cent of bias from the fixed weights argue against a
        tighter tolerance.  The 200 averaged covariances add sqrt(1/200) of their own
        spread, negligible."""
        rng = np.random.default_rng(13)
        n, sigma = 60, 1e-3
        s = make_scene(n, rounding=False, rng=rng)
        T, covs = [], []
        for i in range(1000):
            x1, x2 = noisy(s, sigma, rng)
            m = refine_motion_robust(x1, x2, estimate_motion(x1, x2), global_start=False)
            T.append(m.T)
            if i < 200:
                covs.append(refined_covariance(x1, x2, m, sigma=sigma,
                                               weights=robust_weights(x1, x2, m)).cov_T)
        emp, c = np.cov(np.array(T).T), np.mean(covs, axis=0)
        assert np.linalg.norm(c - emp) < 0.15 * np.linalg.norm(emp)

    def test_global_start_changes_nothing(self):
        """On 20 draws of the Monte Carlo set-up (60 points, sigma = 1e-3) the Cauchy fit from
        the global start equals the one from the linear start alone, to the LM tolerance."""
        rng = np.random.default_rng(23)
        s = make_scene(60, rounding=False, rng=rng)
        for _ in range(20):
            x1, x2 = noisy(s, 1e-3, rng)
            lin = estimate_motion(x1, x2)
            a = refine_motion_robust(x1, x2, lin)
            b = refine_motion_robust(x1, x2, lin, global_start=False)
            assert np.abs(a.R - b.R).max() < 1e-7 and np.abs(a.T - b.T).max() < 1e-7

    def test_weights_are_the_loss_derivative_over_r(self):
        """w(r) = rho'(r) / r for rho(r) = (c s)^2 / 2 log(1 + (r / (c s))^2), by central
        differences at the scale s the weights use."""
        r = np.random.default_rng(0).normal(size=101)
        cs = 2.0 * 1.4826 * np.median(np.abs(r))
        rho = lambda x: cs ** 2 / 2 * np.log1p((x / cs) ** 2)      # noqa: E731
        eps = 1e-6
        d = (rho(r + eps) - rho(r - eps)) / (2 * eps)
        assert np.allclose(cauchy_weights(r, 2.0) * r, d, rtol=1e-7, atol=1e-9)

    def test_noise_free_recovery(self):
        s = make_scene(20, rounding=False, rng=np.random.default_rng(1))
        r = refine_motion_robust(s.x1_n, s.x2_n, estimate_motion(s.x1_n, s.x2_n))
        assert r.algorithm == "weng+cauchy"
        assert np.abs(r.R - s.R).max() < 1e-9
        assert np.abs(r.T - s.T / np.linalg.norm(s.T)).max() < 1e-9

    def test_bounds_the_pull_of_gross_errors(self):
        """60 points, sigma 1e-3, 4 of them moved by 15 sigma off their epipolar lines in
        image 2 (along the line a move is no error): over 40 draws the
        Cauchy fit's translation error is below the squared fit's, and the moved points get
        the smallest weights."""
        rng = np.random.default_rng(7)
        err = np.zeros(2)
        for _ in range(40):
            s = make_scene(60, rounding=False, rng=rng)
            x1, x2 = noisy(s, 1e-3, rng)
            line = homogeneous(s.x1_n[:4]) @ (skew(s.T) @ s.R).T       # E x_i: epipolar lines
            normal = line[:, :2] / np.linalg.norm(line[:, :2], axis=1)[:, None]
            x2[:4] += 15e-3 * rng.choice([-1.0, 1.0], size=(4, 1)) * normal
            lin = estimate_motion(x1, x2)
            a, b = refine_motion(x1, x2, lin), refine_motion_robust(x1, x2, lin)
            t = s.T / np.linalg.norm(s.T)
            err += [np.linalg.norm(a.T - t), np.linalg.norm(b.T - t)]
            w = robust_weights(x1, x2, b)
            assert np.sum(np.argsort(w)[:6] < 4) >= 3
        assert err[1] < 0.8 * err[0], err


class TestTangentBasis:
    def test_orthonormal_complement_and_the_svd_basis(self):
        """B (3, 2): B^T B = I, B^T T = 0, and the basis of numpy's SVD of T^T (which the
        closed form replaced), signs included, for random directions and the axes (+-0 too)."""
        rng = np.random.default_rng(3)
        Ts = [t / np.linalg.norm(t) for t in rng.normal(size=(500, 3))]
        Ts += [s * e for e in np.eye(3) for s in (1.0, -1.0)] + [np.array([-0.0, 1.0, 0.0])]
        for T in Ts:
            B = tangent_basis(T)
            assert np.abs(B.T @ B - np.eye(2)).max() < 1e-15 and np.abs(B.T @ T).max() < 1e-15
            assert np.abs(B - np.linalg.svd(T[None, :])[2][1:].T).max() < 1e-14


class TestRotationLogExp:
    def test_inverse_of_each_other_and_of_scipy(self):
        from scipy.spatial.transform import Rotation

        from twoview_cli.motion.linalg import rotation_exp, rotation_log
        rng = np.random.default_rng(0)
        for angle in (0.0, 1e-9, 1e-4, 0.3, 2.0, np.pi - 1e-6):
            axis = rng.normal(size=3)
            rv = axis / np.linalg.norm(axis) * angle
            R = Rotation.from_rotvec(rv).as_matrix()
            assert np.abs(rotation_exp(rv) - R).max() < 1e-12
            assert np.abs(rotation_log(R) - rv).max() < 1e-9


class TestCalibrationUncertainty:
    """dp/dk by the implicit function theorem against finite differences, and the calibration
    share of the covariance against Monte Carlo with perturbed K."""

    F, C = 800.0, (320.0, 240.0)

    def pixels(self, seed):
        s = make_scene(150, rounding=False, rng=np.random.default_rng(seed))
        K = np.array([[self.F, 0, self.C[0]], [0, self.F, self.C[1]], [0, 0, 1.0]])
        px = [x * self.F + self.C for x in (s.x1_n, s.x2_n)]
        return s, K, px

    @staticmethod
    def normalise(px, k):
        fx, fy, cx, cy = k
        return (px - [cx, cy]) / [fx, fy]

    @staticmethod
    def jac(x_n, k):
        """d x_n / d(fx, fy, cx, cy): (N, 2, 4)."""
        fx, fy = k[0], k[1]
        d = np.zeros((len(x_n), 2, 4))
        d[:, 0, 0], d[:, 1, 1] = -x_n[:, 0] / fx, -x_n[:, 1] / fy
        d[:, 0, 2], d[:, 1, 3] = -1 / fx, -1 / fy
        return d

    def fit(self, px, k):
        x1, x2 = self.normalise(px[0], k), self.normalise(px[1], k)
        return x1, x2, refine_motion(x1, x2, estimate_motion(x1, x2))

    @pytest.mark.parametrize("weighted", [False, True])
    def test_sensitivity_matches_finite_differences(self, weighted):
        """Unweighted, and with fixed weights (0.2-5) in both the fit and dp/dk."""
        from twoview_cli.motion.refine import tangent_basis
        from twoview_cli.motion.refined_covariance import calibration_sensitivity
        from twoview_cli.motion.linalg import rotation_log
        s, K, px = self.pixels(1)
        k0 = np.array([self.F, self.F, *self.C])
        w = np.random.default_rng(9).uniform(0.2, 5.0, len(px[0])) if weighted else None
        x1, x2, m = self.fit(px, k0)
        D = calibration_sensitivity(x1, x2, m, self.jac(x1, k0), self.jac(x2, k0), w)
        B = tangent_basis(m.T)
        for j in range(4):
            h = np.zeros(4)
            h[j] = 1e-3 * (self.F if j < 2 else 1.0)
            ends = []
            for sign in (1, -1):
                a, b = self.normalise(px[0], k0 + sign * h), self.normalise(px[1], k0 + sign * h)
                r = refine_motion(a, b, m, weights=w)
                ends.append(np.concatenate([rotation_log(r.R @ m.R.T), B.T @ (r.T - m.T)]))
            num = (ends[0] - ends[1]) / (2 * h[j])
            assert np.linalg.norm(num - D[:, j]) < 1e-4 * np.linalg.norm(D[:, j]) + 1e-12, j

    def test_covariance_matches_monte_carlo_with_perturbed_K(self):
        """The calibration share's std (sqrt of the trace) of omega and T-hat against 550 fits
        (local_fit) with K drawn from N(K, cov_k).  Sizing (conftest): the RMS of a Gaussian 3-vector of
        covariance C from N draws has relative std 1 / sqrt(2 k N) with k = r = tr(C)^2 /
        ||C||^2 (2.14 and 2.00 here); 95 % power against a 10 % std error at a 3-sigma
        tolerance needs N >= 1080 / k = 505 / 540: N = 550, tolerance 3 / sqrt(2 k N) = 0.062
        / 0.064 (was 1500 fits at 0.15).  The first-order share is exact to ~1 % here (seeds
        3, 4 at N = 1100: 0.011 / 0.001)."""
        from twoview_cli.motion.refined_covariance import calibration_covariance
        from twoview_cli.motion.linalg import rotation_log
        s, K, px = self.pixels(2)
        k0 = np.array([self.F, self.F, *self.C])
        cov_k = np.diag([4.0, 4.0, 2.0, 2.0]) ** 2
        x1, x2, m = self.fit(px, k0)
        c = calibration_covariance(x1, x2, m, self.jac(x1, k0), self.jac(x2, k0), cov_k)
        rng = np.random.default_rng(3)
        om, T, n = [], [], 550
        for i in range(n):
            k = rng.multivariate_normal(k0, cov_k)
            a, b = self.normalise(px[0], k), self.normalise(px[1], k)
            rv, t = local_fit(a, b)                       # the optimum refine_motion keeps:
            if i < 20:                                    # checked on the first 20 draws
                g = refine_motion(a, b, estimate_motion(a, b))
                assert np.abs(g.rotvec - rv).max() < 1e-7 and np.abs(g.T - t).max() < 1e-7
            om.append(rotation_log(m.R.T @ rotation_exp(rv)))     # right perturbation
            T.append(t)
        emp_om, emp_T = np.cov(np.array(om).T), np.cov(np.array(T).T)
        for emp, C in ((emp_om, c.cov_omega), (emp_T, c.cov_T)):
            k = np.trace(C) ** 2 / np.sum(C * C)
            assert abs(np.sqrt(np.trace(emp) / np.trace(C)) - 1) < 3 / np.sqrt(2 * k * n), k

    def test_shares_add(self):
        from twoview_cli.motion.refined_covariance import calibration_covariance
        s, K, px = self.pixels(4)
        k0 = np.array([self.F, self.F, *self.C])
        x1, x2, m = self.fit(px, k0)
        a = refined_covariance(x1, x2, m, sigma=1e-3)
        b = calibration_covariance(x1, x2, m, self.jac(x1, k0), self.jac(x2, k0), np.eye(4))
        t = a.plus(b)
        assert np.allclose(t.cov_omega, a.cov_omega + b.cov_omega)
        assert t.rotation_std_deg ** 2 == pytest.approx(a.rotation_std_deg ** 2 + b.rotation_std_deg ** 2)


class TestEstimationLoss:
    """estimation.estimate_general with RunOptions.loss."""

    def samples(self, seed):
        from twoview_cli.calibration import Calibration
        from twoview_cli.estimation import ConsistentSamples
        rng = np.random.default_rng(seed)
        s = make_scene(80, rounding=False, rng=rng)
        x1, x2 = noisy(s, 1e-3, rng)
        K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
        n = len(x1)
        kept = ConsistentSamples(idx=np.arange(n), x1_px=x1 * 800 + [320, 240],
                                 x2_px=x2 * 800 + [320, 240], x1_n=x1, x2_n=x2,
                                 essential=np.ones(n, bool), cov1_px=np.tile(np.eye(2), (n, 1, 1)),
                                 cov2_px=np.tile(np.eye(2), (n, 1, 1)))
        return s, kept, Calibration(K, np.zeros(5), 640, 480)

    def run(self, seed, **kw):
        from twoview_cli.estimation import IntrinsicsStd, estimate_general
        from twoview_cli.run_options import RunOptions
        s, kept, cal = self.samples(seed)
        return s, estimate_general(kept, len(kept.idx), cal, cal,
                                   RunOptions(**{"noise": "isotropic", **kw}), 1e-9, None,
                                   IntrinsicsStd(None, None, True))

    def test_cauchy_path_and_its_sandwich_covariance(self):
        from twoview_cli.run_options import RunOptions
        s, est = self.run(0, loss="cauchy")
        assert est.motion.algorithm == "weng+cauchy" and est.linear.algorithm == "weng"
        _, kept, _ = self.samples(0)
        w = robust_weights(kept.x1_n, kept.x2_n, est.motion)
        c = refined_covariance(kept.x1_n, kept.x2_n, est.motion, cov1=est.noise.cov1_n,
                               cov2=est.noise.cov2_n, weights=w)
        assert np.allclose(est.errors.cov_T, c.cov_T, rtol=1e-12, atol=0)
        assert RunOptions().loss == "squared"
        _, plain = self.run(0)
        assert plain.motion.algorithm == "weng+sampson"

    def test_unknown_loss_is_an_input_error(self):
        from twoview_cli.errors import InputError
        with pytest.raises(InputError, match="loss"):
            self.run(0, loss="huber")

"""Weng et al. (1989) Section II and the baselines on synthetic Section-V scenes."""

import numpy as np
import pytest

from twoview_cli.errors import InputError, ShapeError
from twoview_cli.motion import (estimate_motion, estimate_motion_lt, estimate_motion_tsai_huang,
                                linear_solution, lt_solution, motion_from_linear)
from twoview_cli.synthetic import make_scene

from conftest import actual_errors, rel_err_E
from twoview_cli.metrics import rel_err_R, rel_err_T

NAMED_MOTIONS = {
    "fig6-index10": ((-0.2, 1, 0.2), 8.0, (3 * np.cos(np.pi / 4), 1.0, -3 * np.sin(np.pi / 4))),
    "fig7": ((1, 0.9, 0.8), 5.0, (0.5, -0.5, -3.0)),
    "fig10": ((1, 0, 0), 5.0, (2.0, 0.0, 2.0)),
    "forward": ((0, 1, 0), 10.0, (0.0, 0.0, -3.0)),
    "backward": ((1, 1, 1), 10.0, (0.0, 0.0, 3.0)),
    "sideways": ((0, 0, 1), 20.0, (3.0, 0.0, 0.0)),
    "rot30": ((1, -1, 0.5), 30.0, (1.0, 1.0, -1.0)),
}


def random_motion(rng: np.random.Generator, max_angle_deg: float = 30.0,
                  t_norm: tuple[float, float] = (0.5, 4.0)) -> tuple[np.ndarray, float, np.ndarray]:
    """A random rotation (uniform axis, angle up to max_angle_deg) and translation.
    -> (axis (3,), angle (degrees), T (3,))."""
    axis = rng.normal(size=3)
    angle = rng.uniform(0.5, max_angle_deg)
    T = rng.normal(size=3)
    T *= rng.uniform(*t_norm) / np.linalg.norm(T)
    return axis, angle, T


EPS = np.finfo(float).eps


def conditioning(sol, s):
    """(kappa, kappa_depth) of a noise-free problem: kappa = lambda_9 / lambda_2 of A^T A, the
    amplification of rounding errors into h (eigenvector perturbation, (3.17): the gap to the
    nearest other eigenvalue is lambda_2 since lambda_1 = 0); kappa_depth = 1 / sin of the
    smallest angle between the rays X' and R X, the amplification of (2.25)'s least squares."""
    w = sol.eigenvalues
    X1, X2 = np.c_[s.x1_obs, np.ones(len(s.x1_obs))], np.c_[s.x2_obs, np.ones(len(s.x2_obs))]
    a = X1 @ s.R.T
    sin = np.linalg.norm(np.cross(a, X2), axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(X2, axis=1))
    return w[-1] / w[1], 1.0 / sin.min()


def check_exact(s, method="w", r=None, c=8.0, from_squares=False):
    """Noise-free recovery (of Weng et al. with ``method``, or the given result r of another
    estimator on the same data) within c * eps times the problem's conditioning, not within what
    one BLAS kernel happened to give: measured below 0.4 * eps * kappa (* kappa_depth) on the
    OpenBLAS Prescott, Haswell and SkylakeX kernels for every scene here; c = 8 leaves a factor 20.
    from_squares: T-hat comes from square roots of its squared components (Tsai-Huang (22)-(24)),
    so an error d in T^2 becomes sqrt(d) where a component is 0: the tolerances are square-rooted."""
    sol = linear_solution(s.x1_obs, s.x2_obs, method)
    r = motion_from_linear(s.x1_obs, s.x2_obs, sol) if r is None else r
    kappa, kappa_depth = conditioning(sol, s)
    tol = c * EPS * kappa
    tol = np.sqrt(tol) if from_squares else tol
    tol_depth = tol * kappa_depth
    t = s.T / np.linalg.norm(s.T)
    assert np.abs(r.R - s.R).max() < tol
    assert np.abs(r.T - t).max() < tol
    assert rel_err_E(r.E, s.E) < tol
    assert np.abs(r.depths - s.depths).max() < tol_depth * np.abs(s.depths).max()
    scale = np.linalg.norm(s.T)
    assert np.abs(r.points1 - s.points1 / scale).max() < tol_depth * np.abs(s.points1 / scale).max()
    assert np.abs(r.points2 - s.points2 / scale).max() < tol_depth * np.abs(s.points2 / scale).max()
    assert r.image_error < tol_depth
    assert not r.translation_vanishes and "negative_depths" not in r.flags
    return r


class TestEstimateMotionNoiseFree:
    @pytest.mark.parametrize("method", ["w", "e"])
    @pytest.mark.parametrize("n", [8, 1000])
    @pytest.mark.parametrize("name", sorted(NAMED_MOTIONS))
    def test_named_motion(self, name, n, method):
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(n, axis, angle, T, rounding=False, rng=np.random.default_rng(n))
        check_exact(s, method)

    @pytest.mark.parametrize("method", ["w", "e"])
    @pytest.mark.parametrize("seed", range(25))
    def test_random_motion(self, seed, method):
        rng = np.random.default_rng(seed)
        axis, angle, T = random_motion(rng, max_angle_deg=30.0)
        s = make_scene(int(rng.integers(8, 60)), axis, angle, T, rounding=False, rng=rng)
        check_exact(s, method)

    def test_rotation_methods_agree(self, scene12):
        a = estimate_motion(scene12.x1_obs, scene12.x2_obs, rotation_method="w")
        b = estimate_motion(scene12.x1_obs, scene12.x2_obs, rotation_method="e")
        assert np.abs(a.R - b.R).max() < 1e-11

    def test_unknown_rotation_method(self, scene12):
        with pytest.raises(InputError, match="rotation method"):
            estimate_motion(scene12.x1_obs, scene12.x2_obs, rotation_method="svd")


E9_ZERO = {"forward", "backward", "sideways"}   # true e9 = 0: outside e9 = 1


class TestTsaiHuang:
    @pytest.mark.parametrize("name", sorted(set(NAMED_MOTIONS) - E9_ZERO))
    def test_named_motion(self, name):
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(20, axis, angle, T, rounding=False, rng=np.random.default_rng(3))
        check_exact(s, r=estimate_motion_tsai_huang(s.x1_obs, s.x2_obs), from_squares=True)

    @pytest.mark.parametrize("name", sorted(E9_ZERO))
    def test_e9_normalisation_cannot_represent_e9_zero(self, name):
        """Documented limitation of (36): when the true e9 is 0 (here T along the optical axis, or
        sideways T with rotation about Z), the normalisation e9 = 1 is impossible."""
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(20, axis, angle, T, rounding=False, rng=np.random.default_rng(3))
        assert abs(s.E[2, 2]) < 1e-12
        r = estimate_motion_tsai_huang(s.x1_obs, s.x2_obs)
        assert actual_errors(r, s)[2] > 1e-3
        assert "small_e9" in r.flags             # ... and it says so

    @pytest.mark.parametrize("name", ["fig10", "rot30", "fig6-index10"])    # |e9| 0.06, 0.034, 0.023
    def test_small_e9_not_flagged_in_general(self, name):
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(20, axis, angle, T, rounding=False, rng=np.random.default_rng(3))
        assert "small_e9" not in estimate_motion_tsai_huang(s.x1_obs, s.x2_obs).flags

    @pytest.mark.parametrize("seed", range(10))
    def test_random_motion(self, seed):
        rng = np.random.default_rng(100 + seed)
        axis, angle, T = random_motion(rng)
        s = make_scene(30, axis, angle, T, rounding=False, rng=rng)
        check_exact(s, r=estimate_motion_tsai_huang(s.x1_obs, s.x2_obs), from_squares=True)


class TestLT:
    def test_noise_free_general_motion(self, scene12):
        check_exact(scene12, r=estimate_motion_lt(scene12.x1_obs, scene12.x2_obs))

    def test_w_is_not_a_rotation_under_noise_and_r_is(self):
        s = make_scene(12, (1, 0.9, 0.8), 5.0, (0.5, -0.5, -3.0), rng=np.random.default_rng(5))
        sol = lt_solution(s.x1_obs, s.x2_obs)
        r = estimate_motion_lt(s.x1_obs, s.x2_obs)
        assert sol.orthogonality_error > 1e-4                     # W is the method's matrix...
        assert np.abs(r.R @ r.R.T - np.eye(3)).max() < 1e-12      # ...R its nearest rotation
        assert np.linalg.det(r.R) > 0 and "rotation_from_nearest" in r.flags

    def test_ratio_formula_special_case(self):
        # Fig. 6 index 0: T has no Z component; Tsai-Huang's ratio formula breaks down there.
        s = make_scene(12, (-0.2, 1, 0.2), 8.0, (3.0, 1.0, 0.0), rounding=False,
                       rng=np.random.default_rng(0))
        r = estimate_motion_lt(s.x1_obs, s.x2_obs)
        w = estimate_motion(s.x1_obs, s.x2_obs)
        assert actual_errors(w, s)[1] < 1e-9
        assert not actual_errors(r, s)[1] < 1e-9


class TestSignDecisions:
    def test_no_false_solution_10000_trials(self, capsys):
        """(2.13) and (2.23) over 10,000 random trials rounded to 256 x 256.

        Measured: every trial with E within 10% is right; within 30%, about 0.1% are wrong,
        all with small |T| / depth and large rotation, where the rotation error left by a
        10-30% error in E exceeds the translational parallax that (2.23) reads.
        """
        rng = np.random.default_rng(2013)
        trials, within10, within30, wrong10, wrong30 = 10_000, 0, 0, 0, 0
        for _ in range(trials):
            axis, angle, T = random_motion(rng)
            s = make_scene(int(rng.integers(8, 30)), axis, angle, T, rng=rng)
            sol = linear_solution(s.x1_obs, s.x2_obs)
            r = motion_from_linear(s.x1_obs, s.x2_obs, sol)
            e = rel_err_E(r.E, s.E)
            if e > 0.3:
                continue
            t = s.T / np.linalg.norm(s.T)
            ts_right = np.sign(sol.T_s @ t) == np.sign(np.sum(r.E * s.E))   # (2.13): E = [T_s]x R
            t_right = r.T is not None and r.T @ t > 0                      # (2.23)
            bad = not (ts_right and t_right)
            within30 += 1
            wrong30 += bad
            if e <= 0.1:
                within10 += 1
                wrong10 += bad
        with capsys.disabled():
            print(f"\nsign decisions: {wrong10} wrong of {within10} trials with E within 10%; "
                  f"{wrong30} wrong of {within30} within 30%; {trials - within30} trials left out "
                  "(E error > 30%: near-degenerate configurations, mostly 8-10 points)")
        assert wrong10 == 0
        assert wrong30 <= 0.002 * within30
        assert trials - within30 < 0.2 * trials


class TestPureRotation:
    def test_noise_free(self):
        s = make_scene(20, (1, 2, 3), 10.0, (0.0, 0.0, 0.0), rounding=False, rng=np.random.default_rng(1))
        r = estimate_motion(s.x1_obs, s.x2_obs)
        assert r.translation_vanishes and r.T is None and r.depths is None
        assert "translation_vanishes" in r.flags
        assert np.abs(r.R - s.R).max() < 1e-9

    def test_rounded(self):
        s = make_scene(50, (1, 2, 3), 10.0, (0.0, 0.0, 0.0), rng=np.random.default_rng(2))
        r = estimate_motion(s.x1_obs, s.x2_obs, alpha=2 * s.pixel_width)
        assert r.translation_vanishes
        angle_err = np.degrees(np.arccos(np.clip((np.trace(r.R @ s.R.T) - 1) / 2, -1, 1)))
        assert angle_err < 0.2

    def test_translation_not_flagged_when_present(self, scene12):
        assert not estimate_motion(scene12.x1_obs, scene12.x2_obs, alpha=1e-3).translation_vanishes


class TestInvalidAndDegenerate:
    def test_planar_points_flagged(self):
        rng = np.random.default_rng(4)
        P = np.column_stack([rng.uniform(-4, 4, 40), rng.uniform(-4, 4, 40), np.full(40, 11.0)])
        s = make_scene(30, points=P, rounding=False)
        sol = linear_solution(s.x1_obs, s.x2_obs)
        assert "rank_deficient" in motion_from_linear(s.x1_obs, s.x2_obs, sol).flags
        assert sol.eigenvalues[1] < 1e-12 * sol.eigenvalues[-1]

    def test_general_scene_not_flagged(self, scene12):
        assert "rank_deficient" not in estimate_motion(scene12.x1_obs, scene12.x2_obs).flags

    def test_too_few_points(self, scene12):
        with pytest.raises(InputError, match="at least 8"):
            estimate_motion(scene12.x1_obs[:7], scene12.x2_obs[:7])

    @pytest.mark.parametrize("bad", [np.nan, np.inf])
    def test_non_finite(self, scene12, bad):
        x = scene12.x1_obs.copy()
        x[3, 1] = bad
        with pytest.raises(InputError, match="NaN or inf"):
            estimate_motion(x, scene12.x2_obs)

    def test_mismatched_shapes(self, scene12):
        with pytest.raises(ShapeError) as e:
            estimate_motion(scene12.x1_obs, scene12.x2_obs[:10])
        assert e.value.actual == (10, 2)

    def test_wrong_layout(self, scene12):
        with pytest.raises(ShapeError, match=r"\(N, 2\)"):
            estimate_motion(scene12.x1_obs.T, scene12.x2_obs.T)

    @pytest.mark.parametrize("fn", [estimate_motion_tsai_huang, estimate_motion_lt])
    def test_baselines_validate(self, fn, scene12):
        with pytest.raises(InputError):
            fn(scene12.x1_obs[:5], scene12.x2_obs[:5])


class TestFig6Claim:
    def test_new_algorithm_beats_lt(self, capsys):
        """Fig. 6 set-up, N = 30 trials per index, rounding to 256 x 256.

        Sizing: at an index the new algorithm wins when its mean error is below L-T's; with
        per-trial coefficients of variation c_new, c_lt (measured with 100 trials: 0.6-1.7,
        L-T 0.8-2.0) that difference is z = (m_lt - m_new) / sqrt((s_new^2 + s_lt^2) / N)
        standard errors: at N = 30, z = 1.1-6.1 (T-hat), 1.9-5.9 (R), so each index is won
        with probability >= 0.86 (T-hat) and the expected count is about 19.5 of 21 with a
        std near 1: "more than 10" stands 8 std below it.  (Was 100 trials per index.)"""
        rng = np.random.default_rng(6)
        rows, N = [], 30
        for k in range(21):
            phi = k / 20 * np.pi / 2
            T = (3 * np.cos(phi), 1.0, -3 * np.sin(phi))
            errs = np.zeros((2, 2))
            for _ in range(N):
                s = make_scene(12, (-0.2, 1, 0.2), 8.0, T, rng=rng)
                _, eT, eR = actual_errors(estimate_motion(s.x1_obs, s.x2_obs), s)
                errs[0] += (eR, eT)
                lt = lt_solution(s.x1_obs, s.x2_obs)          # the paper's L-T: W used as R
                errs[1] += (rel_err_R(lt.W, s.R), rel_err_T(lt.T, s.T))
            rows.append((k, *(errs.ravel() / N)))
        rows = np.array(rows)
        with capsys.disabled():
            print("\nFig. 6: index  R new   R L-T   T new   T L-T")
            for k, rn, tn, rl, tl in rows:
                print(f"        {int(k):5d}  {rn:.4f}  {rl:.4f}  {tn:.4f}  {tl:.4f}")
        assert np.sum(rows[:, 1] < rows[:, 3]) > 10     # R
        assert np.sum(rows[:, 2] < rows[:, 4]) > 10     # T-hat


class TestAtaMatrix:
    def test_equals_design_matrix_product(self):
        from twoview_cli.motion.linalg import homogeneous
        from twoview_cli.motion.weng1989 import ata_matrix, design_matrix
        rng = np.random.default_rng(5)
        X1, X2 = homogeneous(rng.normal(size=(50, 2))), homogeneous(rng.normal(size=(50, 2)))
        A = design_matrix(X1, X2)
        assert np.allclose(ata_matrix(X1, X2), A.T @ A, rtol=1e-13, atol=1e-12)

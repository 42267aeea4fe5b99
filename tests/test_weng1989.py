"""Weng et al. (1989) Section II and the baselines on synthetic Section-V scenes."""

import numpy as np
import pytest

from twoview_cli.errors import InputError, ShapeError
from twoview_cli.motion import (estimate_motion, estimate_motion_lt, estimate_motion_tsai_huang)
from twoview_cli.synthetic import make_scene, random_motion

from conftest import actual_errors, rel_err_E

NAMED_MOTIONS = {
    "fig6-index10": ((-0.2, 1, 0.2), 8.0, (3 * np.cos(np.pi / 4), 1.0, -3 * np.sin(np.pi / 4))),
    "fig7": ((1, 0.9, 0.8), 5.0, (0.5, -0.5, -3.0)),
    "fig10": ((1, 0, 0), 5.0, (2.0, 0.0, 2.0)),
    "forward": ((0, 1, 0), 10.0, (0.0, 0.0, -3.0)),
    "backward": ((1, 1, 1), 10.0, (0.0, 0.0, 3.0)),
    "sideways": ((0, 0, 1), 20.0, (3.0, 0.0, 0.0)),
    "rot30": ((1, -1, 0.5), 30.0, (1.0, 1.0, -1.0)),
}


def check_exact(r, s, tol=1e-9):
    t = s.T / np.linalg.norm(s.T)
    assert np.abs(r.R - s.R).max() < tol
    assert np.abs(r.T - t).max() < tol
    assert rel_err_E(r.E, s.E) < tol
    assert np.abs(r.depths - s.depths).max() < tol * np.abs(s.depths).max()
    scale = np.linalg.norm(s.T)
    assert np.abs(r.points1 - s.points1 / scale).max() < tol * np.abs(s.points1 / scale).max()
    assert np.abs(r.points2 - s.points2 / scale).max() < tol * np.abs(s.points2 / scale).max()
    assert r.image_error < tol
    assert not r.translation_vanishes and "negative_depths" not in r.flags


class TestEstimateMotionNoiseFree:
    @pytest.mark.parametrize("method", ["w", "e"])
    @pytest.mark.parametrize("n", [8, 1000])
    @pytest.mark.parametrize("name", sorted(NAMED_MOTIONS))
    def test_named_motion(self, name, n, method):
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(n, axis, angle, T, rounding=False, rng=np.random.default_rng(n))
        check_exact(estimate_motion(s.x1_obs, s.x2_obs, rotation_method=method), s)

    @pytest.mark.parametrize("method", ["w", "e"])
    @pytest.mark.parametrize("seed", range(25))
    def test_random_motion(self, seed, method):
        rng = np.random.default_rng(seed)
        axis, angle, T = random_motion(rng, max_angle_deg=30.0)
        s = make_scene(int(rng.integers(8, 60)), axis, angle, T, rounding=False, rng=rng)
        check_exact(estimate_motion(s.x1_obs, s.x2_obs, rotation_method=method), s)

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
        check_exact(estimate_motion_tsai_huang(s.x1_obs, s.x2_obs), s)

    @pytest.mark.parametrize("name", sorted(E9_ZERO))
    def test_e9_normalisation_cannot_represent_e9_zero(self, name):
        """Documented limitation of (36): when the true e9 is 0 (here T along the optical axis, or
        sideways T with rotation about Z), the normalisation e9 = 1 is impossible."""
        axis, angle, T = NAMED_MOTIONS[name]
        s = make_scene(20, axis, angle, T, rounding=False, rng=np.random.default_rng(3))
        assert abs(s.E[2, 2]) < 1e-12
        assert actual_errors(estimate_motion_tsai_huang(s.x1_obs, s.x2_obs), s)[2] > 1e-3

    @pytest.mark.parametrize("seed", range(10))
    def test_random_motion(self, seed):
        rng = np.random.default_rng(100 + seed)
        axis, angle, T = random_motion(rng)
        s = make_scene(30, axis, angle, T, rounding=False, rng=rng)
        check_exact(estimate_motion_tsai_huang(s.x1_obs, s.x2_obs), s)


class TestLT:
    def test_noise_free_general_motion(self, scene12):
        check_exact(estimate_motion_lt(scene12.x1_obs, scene12.x2_obs), scene12, tol=1e-8)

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
            r = estimate_motion(s.x1_obs, s.x2_obs)
            e = rel_err_E(r.E, s.E)
            if e > 0.3:
                continue
            t = s.T / np.linalg.norm(s.T)
            ts_right = np.sign(r.T_s @ t) == np.sign(np.sum(r.E * s.E))   # (2.13): E = [T_s]x R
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
        r = estimate_motion(s.x1_obs, s.x2_obs)
        assert "rank_deficient" in r.flags
        assert r.eigenvalues[1] < 1e-12 * r.eigenvalues[-1]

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
        """Fig. 6 set-up, 100 trials per index, rounding to 256 x 256."""
        rng = np.random.default_rng(6)
        rows = []
        for k in range(21):
            phi = k / 20 * np.pi / 2
            T = (3 * np.cos(phi), 1.0, -3 * np.sin(phi))
            errs = np.zeros((2, 2))
            for _ in range(100):
                s = make_scene(12, (-0.2, 1, 0.2), 8.0, T, rng=rng)
                for j, fn in enumerate((estimate_motion, estimate_motion_lt)):
                    r = fn(s.x1_obs, s.x2_obs)
                    _, eT, eR = actual_errors(r, s)
                    errs[j] += (eR, eT)
            rows.append((k, *(errs.ravel() / 100)))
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

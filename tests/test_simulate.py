"""``twoview simulate``: reduced-trial runs asserting the papers' qualitative findings, the
outputs and the CLI.  Each test picks its own seed (the experiments seed their own
``default_rng`` from it through SeedSequence)."""

import csv
import io
import re

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli import simulate
from twoview_cli.cli.main import cli
from twoview_cli.errors import InputError
from twoview_cli.simulate import execution, fig6, fig7_8, fig11_15, fig16, params, sweeps
from twoview_cli.metrics import axis_angle, rel_err_axis_angle, rel_err_depths, rel_err_E
from twoview_cli.synthetic import make_scene, rotation_matrix


def run1(name, seed, **overrides):
    trials = overrides.pop("trials", None)
    (r,) = simulate.run(name, overrides, trials=trials, seed=seed)
    return r


def ratios(r, a, b):
    return np.mean(r.column(a)) / np.mean(r.column(b))


class TestErrors:
    def test_axis_angle_roundtrip(self):
        rng = np.random.default_rng(1)
        axis = rng.normal(size=3)
        n, th = axis_angle(rotation_matrix(axis, 23.0))
        assert np.allclose(n, axis / np.linalg.norm(axis)) and np.isclose(np.degrees(th), 23.0)

    def test_relative_errors(self):
        rng = np.random.default_rng(2)
        R = rotation_matrix(rng.normal(size=3), 10.0)
        ax, an = rel_err_axis_angle(rotation_matrix((0, 0, 1), 11.0), rotation_matrix((0, 0, 1), 10.0))
        assert ax < 1e-12 and np.isclose(an, 0.1)
        assert rel_err_E(-R, R) == 0.0                                   # E up to sign
        D = rng.uniform(1, 2, size=(5, 2))
        assert np.isclose(rel_err_depths(1.1 * D, D), 0.1) and np.isnan(rel_err_depths(None, D))


class TestCoerce:
    def test_types(self):
        assert params.coerce("t_norms", [0.5], "0.5:4.5:5") == [0.5, 1.5, 2.5, 3.5, 4.5]
        assert params.coerce("n_points", [8], "8:11") == [8, 9, 10, 11]
        assert params.coerce("axes", [(1.0, 0.0, 0.0)], "1,0,0;0,1,0") == [(1, 0, 0), (0, 1, 0)]
        assert params.coerce("axis", (1.0, 0.0, 0.0), "0,1,2") == (0, 1, 2)
        assert params.coerce("rounding", True, "false") is False
        assert params.coerce("n_points", 12, 9) == 9

    @pytest.mark.parametrize("key,default,value", [
        ("n_points", 12, "7"), ("n_points", 12, "9.5"), ("axis", (1.0, 0.0, 0.0), "1,0"),
        ("axis", (1.0, 0.0, 0.0), "0,0,0"), ("image_size", 2.0, "-1"), ("angle_deg", 5.0, "nan"),
        ("rounding", True, "maybe"), ("t_norms", [0.5], "a,b"), ("trials", 100, "0")])
    def test_rejects(self, key, default, value):
        with pytest.raises(InputError):
            params.coerce(key, default, value)

    def test_unknown_parameter(self):
        with pytest.raises(InputError, match="no parameter"):
            simulate.resolve_params(simulate.EXPERIMENTS["fig10"], {"T": "1,0,0"})


class TestDeterminism:
    def test_same_seed_same_numbers_any_jobs(self):
        kw = dict(trials=4, t_norms=[1.0, 3.0], seed=11)
        a = simulate.run("fig10", {"t_norms": kw["t_norms"]}, trials=4, seed=11, jobs=1)[0]
        b = simulate.run("fig10", {"t_norms": kw["t_norms"]}, trials=4, seed=11, jobs=2)[0]
        c = simulate.run("fig10", {"t_norms": kw["t_norms"]}, trials=4, seed=12, jobs=1)[0]
        assert simulate.csv_bytes(a) == simulate.csv_bytes(b)
        assert simulate.csv_bytes(a) != simulate.csv_bytes(c)

    def test_seeds_do_not_depend_on_other_experiments(self):
        s = execution.seeds_for("fig10", 3, 4)
        assert [x.generate_state(2).tolist() for x in s] == \
               [x.generate_state(2).tolist() for x in execution.seeds_for("fig10", 3, 4)]
        assert s[0].generate_state(2).tolist() != execution.seeds_for("fig11", 3, 4)[0].generate_state(2).tolist()


class TestFig6:
    def test_new_beats_lt(self):
        r = run1("fig6", 6, trials=10, n_directions=5)
        assert ratios(r, "R_lt", "R_new") > 2 and ratios(r, "T_lt", "T_new") > 2
        assert r.reproduced
        # L-T without rounding: exact inside, wrong at the special cases 0 and 20 (Sec. V-A).
        t = r.column("T_lt_exact")
        assert np.all(t[1:-1] < 1e-9) and t[0] > 1e-3 and t[-1] > 1e-3

    def test_swapped_algorithms_fail(self, monkeypatch):
        monkeypatch.setattr(fig6, "VARIANTS", (("lt", True), ("weng", True), ("lt", False)))
        r = run1("fig6", 6, trials=10, n_directions=5)
        assert not r.reproduced and r.verdict.startswith("NOT")


class TestFig7:
    def test_estimates_track_actual_errors(self):
        # 200 trials of 9 points: one sequence of the paper's 20 is too short to pin the rank
        # correlation (measured 0.3-0.8 over seeds; 0.54-0.68 with 200).
        r = run1("fig7", 7, trials=200)
        for q in fig7_8.QUANTITIES:
            assert sweeps.spearman(r.column(f"{q}_actual"), r.column(f"{q}_estimated")) > 0.45
        assert len(r.rows) == 200


class TestFig8:
    def test_deviation_about_half(self):
        r = run1("fig8", 8, trials=60, n_points=[9, 10, 12, 14])
        for n, row in zip(r.column("n_points"), r.rows):
            d = dict(zip(r.columns, row))
            for q in fig7_8.QUANTITIES:
                q_ratio = d[f"{q}_deviation"] / d[f"{q}_actual"]
                # n = 9 is heavy-tailed (near-degenerate draws): 0.7 is met from n = 10 on.
                assert q_ratio <= (0.7 if n >= 10 else 1.0), (n, q, q_ratio)
        e = r.column("E_actual")
        assert e[0] > 1.5 * e[-1]                     # errors fall quickly beyond 8 points


class TestFig9:
    def test_depth_error_falls_with_points(self):
        r = run1("fig9", 9, trials=40, n_points=[8, 12, 20])
        e = r.column("depth_error")
        assert e[0] > 2 * e[-1] and e[1] > e[-1]


class TestFig10:
    def test_translation_magnitude(self):
        r = run1("fig10", 10, trials=40, t_norms=[0.5, 1.5, 2.5, 3.5, 4.5])
        T, D, R = r.column("T_error"), r.column("depth_error"), r.column("R_error")
        assert T[0] > 3 * T[-1] and D[0] > 3 * D[-1]
        assert np.all(np.diff(T) < 0)
        assert R.max() / R.min() <= 2.0
        assert r.reproduced


class TestFig11:
    def test_orthogonal_translation_is_better(self):
        r = run1("fig11", 21, trials=50, n_directions=2)
        ratio, _ = fig11_15.index_ratios(r.rows, 2)
        assert np.all(ratio[:, :2] > 1.3), ratio      # R and T-hat: index 20 below index 0


class TestFig15:
    def test_narrow_field_is_worse_when_parallel(self):
        r = run1("fig15", 15, trials=30, n_directions=2)
        a = r.column("T_error") / r.column("T_error_ref")        # narrow / wide per row
        idx = r.column("index")
        assert np.all(a > 1) and np.mean(a[idx == 0]) > np.mean(a[idx == 1])


class TestFig16:
    def test_halving_resolution_doubles_errors(self):
        r = run1("fig16", 16, trials=100)             # m = 6..10
        arr = np.array([row[6:] for row in r.rows]).reshape(2, 5, 3)
        per_curve = np.exp(np.mean(np.log(arr[:, :-1] / arr[:, 1:]), axis=1))
        assert np.all((per_curve >= 1.5) & (per_curve <= 2.7)), per_curve
        assert r.reproduced


class TestTsaiHuangTables:
    def test_tables(self):
        r = run1("tsai-huang-tables", 84, trials=100)
        assert r.reproduced, r.verdict
        th = [dict(zip(r.columns, row)) for row in r.rows if row[4] == "tsai-huang"]
        t4 = {d["motion"]: d for d in th if d["table"] == "IV"}
        assert t4["B"]["E_error"] > 3 * t4["A"]["E_error"]
        t1 = [d["E_error"] for d in th if d["table"] == "I"]
        assert t1[0] < 1e-9 and t1[-1] > 0.1


class TestOutputs:
    def test_csv_png_txt(self, tmp_path):
        r = run1("fig13", 13, trials=2, n_directions=3)
        paths = simulate.write_outputs(simulate.EXPERIMENTS["fig13"], r, tmp_path)
        assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        header = next(csv.reader(io.StringIO(paths["csv"].read_text())))
        assert tuple(header) == r.columns
        assert paths["txt"].read_text().startswith(f"fig13: {r.verdict}")


def documented_columns(exp):
    """Column names listed in ``CSV columns`` of the experiment's module docstring."""
    import sys
    mod = sys.modules[exp.units.__module__]
    return set(re.findall(r"``([^`]+)``", mod.__doc__))


class TestSimulateCommand:
    def test_all_writes_every_experiment(self, tmp_path):
        res = CliRunner().invoke(cli, ["simulate", "all", "--trials", "2", "-q", "--out",
                                       str(tmp_path), "--set", "n_directions=3"])
        assert res.exit_code == 0, res.output
        for name, exp in simulate.EXPERIMENTS.items():
            for ext in ("csv", "png", "txt"):
                assert (tmp_path / f"{name}.{ext}").stat().st_size > 0
            header = (tmp_path / f"{name}.csv").read_text().splitlines()[0].split(",")
            assert tuple(header) == exp.columns
            doc = " ".join(documented_columns(exp))
            assert all(c in doc for c in header), (name, [c for c in header if c not in doc])
            assert re.search(rf"^{re.escape(name)}: (reproduced|NOT reproduced)", res.output, re.M)

    def test_jobs_do_not_change_output(self, tmp_path):
        args = ["simulate", "fig16", "--trials", "3", "-q", "--set", "m_values=6,7"]
        for j in ("1", "2"):
            res = CliRunner().invoke(cli, args + ["-j", j, "--out", str(tmp_path / j)])
            assert res.exit_code == 0, res.output
        assert (tmp_path / "1" / "fig16.csv").read_bytes() == (tmp_path / "2" / "fig16.csv").read_bytes()

    def test_named_override(self, tmp_path):
        res = CliRunner().invoke(cli, ["simulate", "fig7", "--trials", "3", "--points", "10", "--no-rounding",
                                       "-q", "--out", str(tmp_path)])
        assert res.exit_code == 0, res.output
        txt = (tmp_path / "fig7.txt").read_text()
        assert "n_points = 10" in txt and "rounding = false" in txt

    @pytest.mark.parametrize("args", [["nope"], ["fig10", "--translation", "1,0,0"], ["fig7", "--axis", "1,2"],
                                      ["fig7", "--set", "trials"], ["fig8", "--points", "5:9"],
                                      ["all", "--set", "bogus=1"]])
    def test_bad_input_exits_2(self, args, tmp_path):
        res = CliRunner().invoke(cli, ["simulate", *args, "-q", "--out", str(tmp_path)])
        assert res.exit_code == 2, res.output
        assert not list(tmp_path.iterdir())


class TestSimulateCommandInput:
    """Every bad option value gives exit 2 and one line on stderr, never a traceback."""

    def test_list_without_experiment_lists_them(self):
        res = CliRunner().invoke(cli, ["simulate", "--list"])
        assert res.exit_code == 0, res.output
        names = [line.split(":")[0] for line in res.output.splitlines()]
        assert names == list(simulate.EXPERIMENTS)

    def test_list_with_experiment_prints_its_parameters(self):
        res = CliRunner().invoke(cli, ["simulate", "fig10", "--list"])
        assert res.exit_code == 0, res.output
        assert res.output.splitlines()[0] == "fig10:"
        keys = {line.split("=")[0].strip() for line in res.output.splitlines()[1:]}
        assert keys == set(simulate.EXPERIMENTS["fig10"].defaults)

    def test_missing_experiment_is_a_usage_error(self):
        res = CliRunner().invoke(cli, ["simulate"])
        assert res.exit_code == 2 and "EXPERIMENT" in res.output

    @pytest.mark.parametrize("args", [
        ["fig7", "--set", "T=0,0,0"], ["fig7", "--translation", "0,0,0"],
        ["fig12", "--set", "translations=0,0,0;1,0,0;1,1,1"], ["fig7", "--set", "T=1e-320,0,0"],
        ["fig7", "--set", "angle_deg=nan"], ["fig7", "--angle", "inf"], ["fig7", "--set", "object_size=-1"],
        ["fig7", "--set", "object_size=1e308"], ["fig7", "--set", "object_distance=1e-300"],
        ["fig7", "--image-size", "1e300"], ["fig10", "--set", "t_norms=1e308:1e308:3"],
        ["fig7", "--seed", "-1"], ["fig7", "--trials", str(10 ** 12)], ["fig7", "--trials", "1e9"],
        ["fig8", "--set", "n_points="], ["fig8", "--points", ""], ["fig7", "--axis", "1,,"],
        ["fig7", "--axis", "a,b,c"], ["fig7", "--translation", "1;2;3"], ["fig7", "--set", "T=1,2,3,4"],
        ["fig10", "--set", "t_norms=1:2:0"], ["fig10", "--set", "t_norms=inf:2:3"],
        ["fig8", "--set", "n_points=8:1e400"], ["fig8", "--set", "n_points=1e400"],
        ["fig8", "--set", "n_points=8:100000000"], ["fig7", "--resolution", str(2 ** 40)],
        ["fig16", "--set", "m_values=6"], ["fig16", "--set", "m_values=40"], ["fig7", "--set", "=3"],
        ["fig11", "--set", "n_directions=1e9"], ["tsai-huang-tables", "--set", "delta_z=1e-300"],
        ["tsai-huang-tables", "--set", "motion_b_ratios=0,0"]])
    def test_bad_value_exits_2_with_one_line(self, args, tmp_path):
        res = CliRunner().invoke(cli, ["simulate", *args, "--trials", "1", "-q", "--out", str(tmp_path)]
                                 if "--trials" not in args else ["simulate", *args, "-q", "--out", str(tmp_path)])
        assert res.exit_code == 2, (res.output, res.exception)
        assert isinstance(res.exception, SystemExit)                   # no traceback
        lines = [line for line in res.output.splitlines() if line.startswith(("twoview: error:", "Error:"))]
        assert len(lines) == 1, res.output
        assert not list(tmp_path.iterdir())

    def test_large_seed_and_jobs_run(self, tmp_path):
        res = CliRunner().invoke(cli, ["simulate", "fig7", "--trials", "2", "--seed", str(2 ** 40), "-j", "1000",
                                       "-q", "--out", str(tmp_path)])
        assert res.exit_code == 0, res.output
        assert (tmp_path / "fig7.csv").read_text().count("\n") == 3


def perturbed_projections(points1, R, T, p, ds):
    """Measurements (N, 4) of simulate/fisher.py's model after moving the motion by p (5,) and
    the structure (x, y, z) of the points by ds (N, 3) (for finite differences)."""
    from twoview_cli.motion.linalg import rotation_exp
    from twoview_cli.motion.refine import tangent_basis
    P = np.asarray(points1, float)
    xy, z = P[:, :2] / P[:, 2:3] + ds[:, :2], P[:, 2] + ds[:, 2]
    P = z[:, None] * np.column_stack([xy, np.ones(len(z))])
    t = np.linalg.norm(T)
    T_hat = T / t + tangent_basis(T / t) @ p[3:]
    Q = P @ (rotation_exp(p[:3]) @ R).T + t * T_hat / np.linalg.norm(T_hat)
    return np.hstack([P[:, :2] / P[:, 2:3], Q[:, :2] / Q[:, 2:3]])      # (x1, y1, x2, y2)


class TestFisher:
    """The Cramer-Rao bound of simulate/fisher.py (twoview simulate crb)."""

    def test_jacobians_match_finite_differences(self):
        from twoview_cli.simulate import fisher
        rng = np.random.default_rng(140)
        s = make_scene(n_points=10, rng=rng)
        Jp, Js = fisher.projection_jacobians(s.points1, s.R, s.T)
        n, h = len(s.points1), 1e-6
        zero_p, zero_s = np.zeros(5), np.zeros((n, 3))
        for k in range(5):
            p = np.zeros(5)
            p[k] = h
            fd = (perturbed_projections(s.points1, s.R, s.T, p, zero_s)
                  - perturbed_projections(s.points1, s.R, s.T, -p, zero_s)) / (2 * h)
            # central differences: O(h^2) truncation, O(eps / h) rounding on entries of order 1
            assert np.allclose(fd, Jp[:, :, k], atol=1e-8), k
        for k in range(3):
            ds = np.zeros((n, 3))
            ds[:, k] = h
            fd = (perturbed_projections(s.points1, s.R, s.T, zero_p, ds)
                  - perturbed_projections(s.points1, s.R, s.T, zero_p, -ds)) / (2 * h)
            assert np.allclose(fd, Js[:, :, k], atol=1e-8), k

    def test_bound_is_below_the_refined_estimate_mse(self):
        """400 refined estimates by LM from the linear start (refine_rt); refine_motion, which
        also starts from the pencil and keeps the lowest cost (8x the time), is checked to
        keep that same optimum on the first 20 draws."""
        from twoview_cli.metrics import rel_err_R, rel_err_T
        from twoview_cli.motion import estimate_motion
        from twoview_cli.motion.linalg import homogeneous
        from twoview_cli.motion.refine import refine_motion, refine_rt
        from twoview_cli.simulate import fisher
        rng = np.random.default_rng(141)
        s = make_scene(n_points=16, rng=rng)
        b = fisher.motion_bound(s.points1, s.R, s.T, s.sigma)
        err = []
        for k in range(400):
            x1 = s.x1_n + s.sigma * rng.standard_normal(s.x1_n.shape)
            x2 = s.x2_n + s.sigma * rng.standard_normal(s.x2_n.shape)
            lin = estimate_motion(x1, x2)
            R, T, _, _ = refine_rt(homogeneous(x1), homogeneous(x2), lin.R, lin.T)
            if k < 20:
                g = refine_motion(x1, x2, lin)
                assert np.abs(g.R - R).max() < 1e-7 and np.abs(g.T - T).max() < 1e-7, k
            err.append((rel_err_R(R, s.R) ** 2, rel_err_T(T, s.T) ** 2))
        err = np.array(err)
        mse, se = err.mean(axis=0), err.std(axis=0, ddof=1) / np.sqrt(len(err))
        bound = np.array([b.R_rel ** 2, b.T_rel ** 2])
        assert np.all(bound <= mse + 3 * se), (bound, mse, se)
        # and the bound is attainable at this noise: the refined estimate is close to it
        assert np.all(mse <= 1.6 * bound), (bound, mse)

    def test_bound_scales_with_sigma_and_falls_with_points(self):
        from twoview_cli.simulate import fisher
        rng = np.random.default_rng(142)
        s = make_scene(n_points=40, rng=rng)
        b1 = fisher.motion_bound(s.points1, s.R, s.T, 1e-3)
        b2 = fisher.motion_bound(s.points1, s.R, s.T, 2e-3)
        assert np.isclose(b2.R_rel, 2 * b1.R_rel) and np.isclose(b2.T_rel, 2 * b1.T_rel)
        b_half = fisher.motion_bound(s.points1[:20], s.R, s.T, 1e-3)
        assert b_half.R_rel > b1.R_rel and b_half.T_rel > b1.T_rel


class TestCRB:
    def test_refined_beats_linear_and_nears_the_bound(self):
        r = run1("crb", 14, trials=150, n_points=[12, 40])
        for q in "RT":
            assert np.all(r.column(f"rmse_{q}_refined") < r.column(f"rmse_{q}_linear"))
            eff = r.column(f"eff_{q}_refined")
            assert np.all(eff > 0.6) and np.all(eff < 1 + 4 * r.column(f"eff_{q}_refined_se")), eff
        assert r.column("crb_R")[1] < r.column("crb_R")[0]

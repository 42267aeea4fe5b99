"""How close to the limit: the linear algorithm and its Sampson refinement against the
Cramer-Rao bound (issue 14; not a figure of the papers).

Set-up: the motion of Figs. 7-8 (axis (1, 0.9, 0.8), 5 degrees, T = (0.5, -0.5, -3.0)), 256 x
256, sigma = p / sqrt 12; by default iid Gaussian noise of that sigma on the exact projections
(the likelihood the bound is for; ``gaussian_noise=false`` uses the rounded observations of
Figs. 7-8 instead).  For each number of points, ``trials`` scenes; in each, the bound of
:mod:`twoview_cli.simulate.fisher` (5 motion parameters and the 3-D points, the points
eliminated by the Schur complement), the linear estimate (Weng et al. Sec. II) and its
refinement (Sampson distances, twoview_cli.motion.refine).  Mean squares over the scenes where
both estimates succeeded; efficiency = mean CRB / mean squared error (1 = efficient).

CSV columns: ``n_points``, ``crb_R, crb_T`` (root mean square bounds of the relative errors of
R, ``||dR|| / sqrt 3``, and of T-hat), ``rmse_R_linear, rmse_T_linear, rmse_R_refined,
rmse_T_refined`` (root mean square errors), ``eff_R_linear, eff_T_linear, eff_R_refined,
eff_T_refined`` (efficiencies), ``eff_R_refined_se, eff_T_refined_se`` (their standard errors,
delta method), ``trials_used``.
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, column_map, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import FIG7_MOTION, fixed_motion_scene
from .trials import CRB_SQUARES, crb_trials

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ESTIMATORS = ("linear", "refined")
COLUMNS = (("n_points", "crb_R", "crb_T")
           + tuple(f"rmse_{q}_{e}" for e in ESTIMATORS for q in "RT")
           + tuple(f"eff_{q}_{e}" for e in ESTIMATORS for q in "RT")
           + ("eff_R_refined_se", "eff_T_refined_se", "trials_used"))
DEFAULTS = dict(trials=1000, n_points=list(range(8, 21)) + [30, 50, 100, 200], **FIG7_MOTION,
                gaussian_noise=True, **SCENE_DEFAULTS)
#: The issue's target: refined efficiency of at least this for n >= TARGET_N.
TARGET_EFFICIENCY, TARGET_N = 0.9, 12
#: Reference RMS bounds (R, T-hat) of the issue (30 random scenes of this set-up) by n.
REFERENCE = {8: (1.59e-2, 5.61e-2), 12: (9.35e-3, 3.66e-2), 20: (5.65e-3, 2.15e-2)}


def units(params: dict) -> list[Unit]:
    return [Unit(crb_trials, dict(trials=params["trials"], scene=fixed_motion_scene(params, n),
                                  gaussian_noise=params["gaussian_noise"]))
            for n in params["n_points"]]


def efficiency(bound_sq: np.ndarray, err_sq: np.ndarray) -> tuple[float, float]:
    """(mean(bound_sq) / mean(err_sq), its standard error by the delta method), over (m,) pairs."""
    m = len(err_sq)
    a, b = float(np.mean(bound_sq)), float(np.mean(err_sq))
    if m < 2 or b == 0:
        return a / b if b else float("nan"), float("nan")
    c = np.cov(bound_sq, err_sq)
    eff = a / b
    var = eff ** 2 * (c[0, 0] / a ** 2 + c[1, 1] / b ** 2 - 2 * c[0, 1] / (a * b)) / m
    return eff, float(np.sqrt(max(var, 0.0)))


def _row(n: int, u: np.ndarray) -> tuple:
    ok = np.all(np.isfinite(u), axis=1)
    v = {k: u[ok, i] for i, k in enumerate(CRB_SQUARES)}
    rms = {k: float(np.sqrt(np.mean(x))) if len(x) else float("nan") for k, x in v.items()}
    eff = {(q, e): efficiency(v[f"crb_{q}"], v[f"{e}_{q}"]) if len(v[f"{e}_{q}"]) else (np.nan, np.nan)
           for e in ESTIMATORS for q in "RT"}
    return (n, rms["crb_R"], rms["crb_T"], *(rms[f"{e}_{q}"] for e in ESTIMATORS for q in "RT"),
            *(eff[(q, e)][0] for e in ESTIMATORS for q in "RT"),
            eff[("R", "refined")][1], eff[("T", "refined")][1], int(ok.sum()))


def summarize(params: dict, results: list) -> Finding:
    rows = [_row(n, u) for n, u in zip(params["n_points"], results)]
    c = column_map(COLUMNS, rows)
    ns = c["n_points"]
    big = ns >= TARGET_N
    eff_ref = np.concatenate([c["eff_R_refined"][big], c["eff_T_refined"][big]])
    ok = bool(big.any()) and bool(np.all(eff_ref >= TARGET_EFFICIENCY))
    ref = "; ".join(f"n = {n}: R {c['crb_R'][ns == n][0]:.3g} (issue {r:.3g}), T-hat "
                    f"{c['crb_T'][ns == n][0]:.3g} (issue {t:.3g})"
                    for n, (r, t) in REFERENCE.items() if n in ns)
    parts = []
    for e in ESTIMATORS:
        if big.any():
            parts.append(f"{e} R {np.min(c[f'eff_R_{e}'][big]):.2f}-{np.max(c[f'eff_R_{e}'][big]):.2f}, "
                         f"T-hat {np.min(c[f'eff_T_{e}'][big]):.2f}-{np.max(c[f'eff_T_{e}'][big]):.2f}")
    last = len(ns) - 1
    verdict = (f"{verdict_head(ok)}: efficiency (CRB / MSE) for n >= {TARGET_N} (target >= "
               f"{TARGET_EFFICIENCY} for the refined estimate): {'; '.join(parts) or 'no such n'}.  At "
               f"n = {ns[last]}: linear {c['eff_R_linear'][last]:.2f} (R), {c['eff_T_linear'][last]:.2f} "
               f"(T-hat), refined {c['eff_R_refined'][last]:.2f}, {c['eff_T_refined'][last]:.2f}; at n = "
               f"{ns[0]}: linear {c['eff_R_linear'][0]:.2f}, {c['eff_T_linear'][0]:.2f}, refined "
               f"{c['eff_R_refined'][0]:.2f}, {c['eff_T_refined'][0]:.2f}.  RMS bounds: {ref or '-'}.")
    notes = []
    dropped = int(len(params["n_points"]) * params["trials"] - np.sum(c["trials_used"]))
    if dropped:
        notes.append(f"{dropped} trials where an estimate failed were left out of the means")
    return Finding(rows=rows, verdict=verdict, reproduced=ok, notes=tuple(notes))


def plot(result: ExperimentResult) -> "Figure":
    x = result.column("n_points")
    fig, axes = plotting.panels(3, ["(a) relative error of R", "(b) relative error of T-hat",
                                    "(c) efficiency CRB / MSE"], "number of point correspondences",
                                "root mean square relative error", f"CRB - {result.figure}")
    for ax, q in zip(axes[:2], "RT"):
        ax.plot(x, result.column(f"rmse_{q}_linear"), "--o", ms=3, label="linear (Sec. II)")
        ax.plot(x, result.column(f"rmse_{q}_refined"), "-s", ms=3, label="refined (Sampson)")
        ax.plot(x, result.column(f"crb_{q}"), "k:", label="Cramer-Rao bound")
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax = axes[2]
    for q, st in zip("RT", ("-", "--")):
        ax.plot(x, result.column(f"eff_{q}_linear"), st, marker="o", ms=3, label=f"linear, {q}")
        ax.errorbar(x, result.column(f"eff_{q}_refined"), yerr=result.column(f"eff_{q}_refined_se"),
                    linestyle=st, marker="s", ms=3, capsize=2, label=f"refined, {q}")
    ax.axhline(TARGET_EFFICIENCY, color="k", lw=0.5)
    ax.set_xscale("log")
    ax.set_ylabel("efficiency", fontsize=8)
    return plotting.finalize(fig, axes)


EXPERIMENT = Experiment(
    "crb", "linear and refined estimates vs the Cramer-Rao bound (Fig. 7/8 set-up)",
    "issue 14: the refined (Sampson) estimate should reach an efficiency CRB / MSE of at least 0.9 "
    "for n >= 12; reference RMS bounds of R 1.59e-2 / 9.35e-3 / 5.65e-3 and of T-hat 5.61e-2 / "
    "3.66e-2 / 2.15e-2 at n = 8 / 12 / 20", DEFAULTS, COLUMNS, units, summarize, plot)

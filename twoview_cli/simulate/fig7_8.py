"""Figs. 7-8 of Weng et al. (1989): estimated vs actual errors (Sec. III, (3.49)-(3.50)).

Set-up (Sec. V-B): rotation axis (1, 0.9, 0.8), 5 degrees, T = (0.5, -0.5, -3.0), rounding to
256 x 256, sigma^2 = p^2 / 12.

Fig. 7: one sequence of 20 trials with 9 points.  CSV columns: ``trial, E_actual, E_estimated,
T_actual, T_estimated, R_actual, R_estimated``.

Fig. 8: for each number of points, 20 trials.  CSV columns: ``n_points``, then for q in E, T, R
``q_actual`` (mean actual relative error), ``q_deviation`` (mean |estimated - actual|) and
``q_bias`` (mean estimated - mean actual): ``E_actual, E_deviation, E_bias, T_actual,
T_deviation, T_bias, R_actual, R_deviation, R_bias``.
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import FIG7_MOTION as MOTION
from .sweeps import fixed_motion_scene, spearman
from .trials import METRICS, nanmean, trial_errors

if TYPE_CHECKING:
    from matplotlib.figure import Figure

QUANTITIES = ("E", "T", "R")

FIG7_COLUMNS = ("trial", "E_actual", "E_estimated", "T_actual", "T_estimated", "R_actual", "R_estimated")
FIG7_DEFAULTS = dict(trials=20, n_points=9, **MOTION, **SCENE_DEFAULTS)

#: (quantity, statistic) columns of Fig. 8, quantity-major: reshaped to (n, 3 quantities, 3 stats).
FIG8_STATS = tuple(f"{q}_{s}" for q in QUANTITIES for s in ("actual", "deviation", "bias"))
FIG8_COLUMNS = ("n_points",) + FIG8_STATS
FIG8_DEFAULTS = dict(trials=20, n_points=list(range(8, 21)), **MOTION, **SCENE_DEFAULTS)


def actual_and_estimated(u: dict) -> tuple[np.ndarray, np.ndarray]:
    """(actual (trials, 3), estimated (trials, 3)) relative errors of E, T, R of one unit."""
    return u["errors"][:, 0, [METRICS.index(q) for q in QUANTITIES]], u["estimated"]


# --- Fig. 7 -----------------------------------------------------------------------------------

def fig7_units(params: dict) -> list[Unit]:
    return [Unit(trial_errors, dict(trials=params["trials"], covariance=True,
                                    scene=fixed_motion_scene(params, params["n_points"])))]


def fig7_summarize(params: dict, results: list) -> Finding:
    act, estimated = actual_and_estimated(results[0])
    rows = [(t + 1, act[t, 0], estimated[t, 0], act[t, 1], estimated[t, 1], act[t, 2],
             estimated[t, 2]) for t in range(len(act))]
    rho = [spearman(act[:, k], estimated[:, k]) for k in range(3)]
    # "very similar curves of errors in E, T and R": rank correlation of actual E with T and R.
    sim = [spearman(act[:, 0], act[:, k]) for k in (1, 2)]
    if np.isnan(act[:, 0]).all() or np.isnan(estimated[:, 0]).all():
        return Finding(rows=rows, verdict=f"NOT reproduced: none of the {len(act)} trials gave both an "
                                          f"actual and an estimated error", reproduced=False)
    worst = int(np.nanargmax(act[:, 0])) + 1
    flagged = int(np.nanargmax(estimated[:, 0])) + 1
    ok = min(rho) >= 0.5
    verdict = (f"{verdict_head(ok)}: rank correlation of estimated with actual "
               f"errors over {len(act)} trials is {rho[0]:.2f} (E), {rho[1]:.2f} (T-hat), {rho[2]:.2f} (R); "
               f"actual E errors correlate with T-hat's at {sim[0]:.2f} and R's at {sim[1]:.2f}.  "
               f"The worst trial (actual E error {np.nanmax(act[:, 0]):.3g}) is No. {worst}; the largest "
               f"estimated E error is at No. {flagged}"
               f"{' (the estimate flags it)' if worst == flagged else ''}.")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def fig7_plot(result: ExperimentResult) -> "Figure":
    x = result.column("trial")
    fig, axes = plotting.panels(3, ["(a) E", "(b) T", "(c) R"], "trial No.", "relative error",
                                f"Fig. 7 - {result.figure}")
    for ax, q in zip(axes, QUANTITIES):
        ax.plot(x, result.column(f"{q}_actual"), "-o", ms=3, label="actual")
        ax.plot(x, result.column(f"{q}_estimated"), "--s", ms=3, label="estimated")
        ax.set_xticks(x[::2])
    return plotting.finalize(fig, axes)


# --- Fig. 8 -----------------------------------------------------------------------------------

def fig8_units(params: dict) -> list[Unit]:
    return [Unit(trial_errors, dict(trials=params["trials"], covariance=True, scene=fixed_motion_scene(params, n)))
            for n in params["n_points"]]


def fig8_stats(u: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(actual, deviation, bias) means over the trials, each (3,) for E, T, R."""
    act, estimated = actual_and_estimated(u)
    return nanmean(act), nanmean(np.abs(estimated - act)), nanmean(estimated) - nanmean(act)


def fig8_summarize(params: dict, results: list) -> Finding:
    rows = []
    for n, u in zip(params["n_points"], results):
        a, d, b = fig8_stats(u)
        rows.append((n, *np.column_stack([a, d, b]).ravel()))
    ns = np.array(params["n_points"])
    arr = columns_of(FIG8_COLUMNS, rows, FIG8_STATS).reshape(len(rows), 3, 3)   # (n, quantity, stat)
    ratio = arr[:, :, 1] / arr[:, :, 0]
    sel = ns >= 9
    parts = []
    ok = bool(sel.any())
    for k, q in enumerate(QUANTITIES):
        if sel.any():
            r = ratio[sel, k]
            parts.append(f"{q} {np.mean(r):.2f} ({np.min(r):.2f}-{np.max(r):.2f})")
            ok &= bool(np.max(r) <= 0.7)
    fall = ""
    if 8 in ns and 12 in ns:
        i8, i12 = int(np.where(ns == 8)[0][0]), int(np.where(ns == 12)[0][0])
        fall = (f"  Actual E error falls from {arr[i8, 0, 0]:.3g} at 8 points to "
                f"{arr[i12, 0, 0]:.3g} at 12; deviation/actual at 8 points is "
                f"{', '.join(f'{ratio[i8, k]:.2f}' for k in range(3))} (E, T, R).")
    verdict = (f"{verdict_head(ok)}: deviation / actual error for n >= 9 "
               f"(paper: about one half; test bound 0.7), mean (range) over n: {'; '.join(parts)}.{fall}")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def fig8_plot(result: ExperimentResult) -> "Figure":
    x = result.column("n_points")
    fig, axes = plotting.panels(3, ["(a) E", "(b) T", "(c) R"], "number of point correspondences",
                                "relative error", f"Fig. 8 - {result.figure}")
    for ax, q in zip(axes, QUANTITIES):
        ax.plot(x, result.column(f"{q}_actual"), "-", label="actual error")
        ax.plot(x, result.column(f"{q}_deviation"), linestyle=(0, (8, 3)), label="deviation")
        ax.plot(x, result.column(f"{q}_bias"), linestyle=(0, (2, 2)), label="bias")
        ax.axhline(0, color="k", lw=0.5)
    return plotting.finalize(fig, axes)


FIG7 = Experiment(
    "fig7", "actual and estimated relative errors of E, T, R; 9 points, 20 trials",
    "the estimated errors are strongly correlated with the actual errors; the very similar curves "
    "of E, T and R show that the accuracy of E dominates", FIG7_DEFAULTS, FIG7_COLUMNS,
    fig7_units, fig7_summarize, fig7_plot)

FIG8 = Experiment(
    "fig8", "actual error, deviation and bias of the error estimation vs number of points",
    "errors decrease very quickly beyond 8 points; the mean deviation between estimated and actual "
    "error is about a half of the actual error, except with 8 points", FIG8_DEFAULTS, FIG8_COLUMNS,
    fig8_units, fig8_summarize, fig8_plot)

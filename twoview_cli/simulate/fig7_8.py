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

import numpy as np

from . import plotting
from .core import SCENE_DEFAULTS, Experiment, Unit, nanmean, scene_kwargs, trial_errors

MOTION = dict(axis=(1.0, 0.9, 0.8), angle_deg=5.0, T=(0.5, -0.5, -3.0))
QUANTITIES = ("E", "T", "R")

FIG7_COLUMNS = ("trial", "E_actual", "E_estimated", "T_actual", "T_estimated", "R_actual", "R_estimated")
FIG7_DEFAULTS = dict(trials=20, n_points=9, **MOTION, **SCENE_DEFAULTS)

FIG8_COLUMNS = ("n_points",) + tuple(f"{q}_{s}" for q in QUANTITIES for s in ("actual", "deviation", "bias"))
FIG8_DEFAULTS = dict(trials=20, n_points=list(range(8, 21)), **MOTION, **SCENE_DEFAULTS)


def _scene(params, n):
    return scene_kwargs(params, n_points=n, axis=params["axis"], angle_deg=params["angle_deg"],
                        T=params["T"])


def _pairs(u):
    """(actual (trials, 3), estimated (trials, 3)) of E, T, R."""
    return u["errors"][:, 0, :3], u["estimated"]


def _spearman(a, b):
    ok = ~(np.isnan(a) | np.isnan(b))
    ra, rb = np.argsort(np.argsort(a[ok])), np.argsort(np.argsort(b[ok]))
    return float(np.corrcoef(ra, rb)[0, 1]) if ok.sum() > 2 else float("nan")


# --- Fig. 7 -----------------------------------------------------------------------------------

def fig7_units(params):
    return [Unit(trial_errors, dict(trials=params["trials"], covariance=True,
                                    scene=_scene(params, params["n_points"])))]


def fig7_finish(params, results):
    act, est = _pairs(results[0])
    rows = [(t + 1, act[t, 0], est[t, 0], act[t, 1], est[t, 1], act[t, 2], est[t, 2])
            for t in range(len(act))]
    rho = [_spearman(act[:, k], est[:, k]) for k in range(3)]
    # "very similar curves of errors in E, T and R": rank correlation of actual E with T and R.
    sim = [_spearman(act[:, 0], act[:, k]) for k in (1, 2)]
    worst = int(np.nanargmax(act[:, 0])) + 1
    flagged = int(np.nanargmax(est[:, 0])) + 1
    ok = min(rho) >= 0.5
    verdict = (f"{'reproduced' if ok else 'NOT reproduced'}: rank correlation of estimated with actual "
               f"errors over {len(act)} trials is {rho[0]:.2f} (E), {rho[1]:.2f} (T-hat), {rho[2]:.2f} (R); "
               f"actual E errors correlate with T-hat's at {sim[0]:.2f} and R's at {sim[1]:.2f}.  "
               f"The worst trial (actual E error {np.nanmax(act[:, 0]):.3g}) is No. {worst}; the largest "
               f"estimated E error is at No. {flagged}"
               f"{' (the estimate flags it)' if worst == flagged else ''}.")
    return rows, verdict, ok


def fig7_plot(result):
    x = result.column("trial")
    fig, axes = plotting.panels(3, ["(a) E", "(b) T", "(c) R"], "trial No.", "relative error",
                                f"Fig. 7 - {result.figure}")
    for ax, q in zip(axes, QUANTITIES):
        ax.plot(x, result.column(f"{q}_actual"), "-o", ms=3, label="actual")
        ax.plot(x, result.column(f"{q}_estimated"), "--s", ms=3, label="estimated")
        ax.set_xticks(x[::2])
    return plotting.finish(fig, axes)


# --- Fig. 8 -----------------------------------------------------------------------------------

def fig8_units(params):
    return [Unit(trial_errors, dict(trials=params["trials"], covariance=True, scene=_scene(params, n)))
            for n in params["n_points"]]


def fig8_stats(u):
    """(actual, deviation, bias) means over the trials, each (3,) for E, T, R."""
    act, est = _pairs(u)
    return nanmean(act), nanmean(np.abs(est - act)), nanmean(est) - nanmean(act)


def fig8_finish(params, results):
    rows = []
    for n, u in zip(params["n_points"], results):
        a, d, b = fig8_stats(u)
        rows.append((n, *np.column_stack([a, d, b]).ravel()))
    ns = np.array(params["n_points"])
    arr = np.array([r[1:] for r in rows]).reshape(len(rows), 3, 3)    # (n, quantity, stat)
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
    verdict = (f"{'reproduced' if ok else 'NOT reproduced'}: deviation / actual error for n >= 9 "
               f"(paper: about one half; test bound 0.7), mean (range) over n: {'; '.join(parts)}.{fall}")
    return rows, verdict, ok


def fig8_plot(result):
    x = result.column("n_points")
    fig, axes = plotting.panels(3, ["(a) E", "(b) T", "(c) R"], "number of point correspondences",
                                "relative error", f"Fig. 8 - {result.figure}")
    for ax, q in zip(axes, QUANTITIES):
        ax.plot(x, result.column(f"{q}_actual"), "-", label="actual error")
        ax.plot(x, result.column(f"{q}_deviation"), linestyle=(0, (8, 3)), label="deviation")
        ax.plot(x, result.column(f"{q}_bias"), linestyle=(0, (2, 2)), label="bias")
        ax.axhline(0, color="k", lw=0.5)
    return plotting.finish(fig, axes)


FIG7 = Experiment(
    "fig7", "actual and estimated relative errors of E, T, R; 9 points, 20 trials",
    "the estimated errors are strongly correlated with the actual errors; the very similar curves "
    "of E, T and R show that the accuracy of E dominates", FIG7_DEFAULTS, FIG7_COLUMNS,
    fig7_units, fig7_finish, fig7_plot)

FIG8 = Experiment(
    "fig8", "actual error, deviation and bias of the error estimation vs number of points",
    "errors decrease very quickly beyond 8 points; the mean deviation between estimated and actual "
    "error is about a half of the actual error, except with 8 points", FIG8_DEFAULTS, FIG8_COLUMNS,
    fig8_units, fig8_finish, fig8_plot)

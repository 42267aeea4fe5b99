"""Figs. 13 and 14 of Weng et al. (1989): relative errors vs the rotation axis.

Set-up (Sec. V-C): 12 points, T = (1.732, 0, -1.732), the rotation axis turning in the X-Z plane
from (1, 0, 0) (parallel to the image plane, index 0) to (0, 0, 1) (orthogonal, index 20) in
evenly spaced angles; rotation angle (a) 5 degrees, (b) 15 degrees; rounding to 256 x 256;
100 trials each.  Fig. 13 plots the errors of R, T-hat and the depths; Fig. 14 those of the
rotation axis (``||n_est - n||``) and of the rotation angle (``|theta_est - theta| / theta``).

Fig. 13 CSV columns: ``panel, angle_deg, index, axis_x, axis_y, axis_z, R_error, T_error,
depth_error``.  Fig. 14: ``panel, angle_deg, index, axis_x, axis_y, axis_z, axis_error,
angle_error``.
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import PANELS, SWEEP_ERRORS, direction_sweep, mean_errors, motion_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

HEAD = ("panel", "angle_deg", "index", "axis_x", "axis_y", "axis_z")
FIG13_COLUMNS = HEAD + SWEEP_ERRORS
AXIS_ANGLE_ERRORS = ("axis_error", "angle_error")
FIG14_COLUMNS = HEAD + AXIS_ANGLE_ERRORS
DEFAULTS = dict(trials=100, n_points=12, T=(1.732, 0.0, -1.732), angles_deg=[5.0, 15.0],
                n_directions=21, **SCENE_DEFAULTS)


def _axes(params: dict) -> np.ndarray:
    return direction_sweep(params["n_directions"], (1, 0, 0), (0, 0, 1))


def units(params: dict) -> list[Unit]:
    return motion_units(params, [(ax, a, params["T"]) for a in params["angles_deg"] for ax in _axes(params)])


def _rows(params: dict, results: list, metrics: tuple) -> list[tuple]:
    rows, k = [], 0
    for p, a in zip(PANELS, params["angles_deg"]):
        for i, ax in enumerate(_axes(params)):
            rows.append((p, a, i, *ax, *mean_errors(results[k], metrics)))
            k += 1
    return rows


def fig13_summarize(params: dict, results: list) -> Finding:
    rows = _rows(params, results, ("R", "T", "depth"))
    arr = columns_of(FIG13_COLUMNS, rows, SWEEP_ERRORS).reshape(len(params["angles_deg"]), params["n_directions"], 3)
    spread = np.max(arr, axis=1) / np.min(arr, axis=1)
    ok = bool(np.all(spread <= 2))
    per = "; ".join(f"({p}) {a:g} deg: {s[0]:.2f}, {s[1]:.2f}, {s[2]:.2f}"
                    for p, a, s in zip(PANELS, params["angles_deg"], spread))
    verdict = (f"{verdict_head(ok)}: as the axis turns from (1, 0, 0) to (0, 0, 1) "
               f"the max/min of the mean errors of R, T-hat, depths is {per} (not significant: within "
               f"a factor of 2).")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def _trend(y: np.ndarray) -> float:
    """Least-squares slope of y (n,) over the normalised index 0..1, relative to the mean of y
    (NaN if a point of y is missing)."""
    x = np.linspace(0, 1, len(y))
    if not np.all(np.isfinite(y)):
        return float("nan")
    return float(np.polyfit(x, y, 1)[0] / np.mean(y))


def fig14_summarize(params: dict, results: list) -> Finding:
    rows = _rows(params, results, ("axis", "angle"))
    arr = columns_of(FIG14_COLUMNS, rows, AXIS_ANGLE_ERRORS).reshape(len(params["angles_deg"]),
                                                                  params["n_directions"], 2)
    parts, ok = [], True
    for p, a, panel in zip(PANELS, params["angles_deg"], arr):
        ta, tn = _trend(panel[:, 0]), _trend(panel[:, 1])
        ok &= ta < 0 and tn > 0
        parts.append(f"({p}) {a:g} deg: axis error {panel[0, 0]:.3g} -> {panel[-1, 0]:.3g} "
                     f"(trend {100 * ta:+.0f}%), angle error {panel[0, 1]:.3g} -> {panel[-1, 1]:.3g} "
                     f"(trend {100 * tn:+.0f}%)")
    verdict = (f"{verdict_head(ok)}: from index 0 (axis parallel to the image "
               f"plane) to index {params['n_directions'] - 1} (orthogonal), {'; '.join(parts)} "
               f"(trend = fitted change over the sweep relative to the mean; the paper: axis errors "
               f"slightly decrease, angle errors slightly increase).")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def _plot(result: ExperimentResult, fig_no: int, cols: tuple, labels: tuple) -> "Figure":
    panels = sorted(set(result.column("panel")))
    titles = [f"({p}) rotation angle {result.column('angle_deg', lambda r: r['panel'] == p)[0]:g} deg"
              for p in panels]
    fig, axes = plotting.panels(len(panels), titles, "horizontal index", "relative error",
                                f"Fig. {fig_no} - {result.figure}", logy=True)
    for a, p in zip(axes, panels):
        sel = lambda r: r["panel"] == p       # noqa: E731
        x = result.column("index", sel)
        for c, lab, st in zip(cols, labels, ("-", "--", ":")):
            a.plot(x, result.column(c, sel), st, marker="o", ms=2.5, label=lab)
    return plotting.finalize(fig, axes)


FIG13 = Experiment(
    "fig13", "relative errors vs rotation axis in the X-Z plane; T = (1.732, 0, -1.732)",
    "the rotation axis does not significantly influence the errors of R, T-hat and relative depths",
    DEFAULTS, FIG13_COLUMNS, units, fig13_summarize,
    lambda r: _plot(r, 13, SWEEP_ERRORS, ("R", "T", "relative depths")))

FIG14 = Experiment(
    "fig14", "relative errors of rotation axis and rotation angle vs rotation axis (as Fig. 13)",
    "as the rotation axis turns from parallel to orthogonal to the image plane, the errors in the "
    "rotation axis slightly decrease while those in the rotation angle slightly increase",
    DEFAULTS, FIG14_COLUMNS, units, fig14_summarize,
    lambda r: _plot(r, 14, AXIS_ANGLE_ERRORS, ("rotation axis", "rotation angle")))

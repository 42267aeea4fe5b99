"""Fig. 6 of Weng et al. (1989): relative errors of R and T-hat, new algorithm vs L-T.

Set-up (Sec. V-A): 12 points, rotation axis (-0.2, 1, 0.2), 8 degrees; translation
``T_k = (xz_norm cos(phi_k), t_y, -xz_norm sin(phi_k))``, ``phi_k = k / (n_directions - 1) * 90
deg``, k = 0..20 (the X-Z projection turns from +X to -Z, Y component 1); 100 trials per index.
The new algorithm and L-T run on the same rounded observations; "L-T exact" runs L-T on the
unrounded projections of the same points (the paper's "no roundoff" curve).

CSV columns: ``index, T_x, T_y, T_z`` (the true translation), ``R_new, R_lt, R_lt_exact``
(mean relative error of R), ``T_new, T_lt, T_lt_exact`` (mean ||T-hat error||).
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, column_map, verdict_head
from .params import SCENE_DEFAULTS, scene_kwargs
from .trials import METRICS, count_failures, nanmean, trial_errors

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("index", "T_x", "T_y", "T_z", "R_new", "R_lt", "R_lt_exact", "T_new", "T_lt", "T_lt_exact")
VARIANTS = (("weng", True), ("lt", True), ("lt", False))

DEFAULTS = dict(trials=100, n_points=12, axis=(-0.2, 1.0, 0.2), angle_deg=8.0, xz_norm=3.0,
                t_y=1.0, n_directions=21, **SCENE_DEFAULTS)


def translations(params: dict) -> np.ndarray:
    """The true translations (n_directions, 3) of the sweep."""
    phi = np.linspace(0.0, np.pi / 2, params["n_directions"])
    a = params["xz_norm"]
    return np.column_stack([a * np.cos(phi), np.full_like(phi, params["t_y"]), -a * np.sin(phi)])


def units(params: dict) -> list[Unit]:
    return [Unit(trial_errors, dict(trials=params["trials"], variants=VARIANTS,
                                    scene=scene_kwargs(params, n_points=params["n_points"],
                                                       axis=params["axis"], angle_deg=params["angle_deg"],
                                                       T=tuple(T))))
            for T in translations(params)]


def summarize(params: dict, results: list) -> Finding:
    rows = []
    for k, (T, u) in enumerate(zip(translations(params), results)):
        m = nanmean(u["errors"])            # (variants, metrics)
        rows.append((k, *T, *m[:, METRICS.index("R")], *m[:, METRICS.index("T")]))
    c = column_map(COLUMNS, rows)
    n = len(rows)
    wins_R, wins_T = int(np.sum(c["R_new"] < c["R_lt"])), int(np.sum(c["T_new"] < c["T_lt"]))
    ratio_R, ratio_T = np.mean(c["R_lt"]) / np.mean(c["R_new"]), np.mean(c["T_lt"]) / np.mean(c["T_new"])
    ok = ratio_R > 1 and ratio_T > 1
    exact = c["T_lt_exact"]
    exact_ends = max(exact[0], exact[-1])
    exact_mid = float(np.nanmax(exact[1:n - 1])) if n > 2 else float("nan")
    verdict = (f"{verdict_head(ok)}: averaged over the {n} directions the "
               f"L-T errors are {ratio_R:.2f}x (R) and {ratio_T:.2f}x (T-hat) those of the new "
               f"algorithm; the new algorithm is better at {wins_R}/{n} indices for R and "
               f"{wins_T}/{n} for T-hat.  L-T without rounding: T-hat error {exact[0]:.3g} at index 0 "
               f"and {exact[-1]:.3g} at index {n - 1}, at most {exact_mid:.2g} in between "
               f"({'as' if exact_ends > 100 * max(exact_mid, 1e-15) else 'unlike'} the paper's "
               f"special cases).")
    notes = []
    f = count_failures(results)
    if f:
        notes.append(f"{f} trials of the new algorithm failed and were left out")
    return Finding(rows=rows, verdict=verdict, reproduced=ok, notes=tuple(notes))


def plot(result: ExperimentResult) -> "Figure":
    x = result.column("index")
    fig, axes = plotting.panels(2, ["(a) relative errors of R", "(b) relative errors of T"],
                                "horizontal index", "relative error", f"Fig. 6 - {result.figure}")
    for ax, q in zip(axes, ("R", "T")):
        ax.plot(x, result.column(f"{q}_new"), "-o", ms=3, label="new algorithm")
        ax.plot(x, result.column(f"{q}_lt"), "--s", ms=3, label="L-T")
        ax.plot(x, result.column(f"{q}_lt_exact"), ":^", ms=3, label="L-T, no roundoff")
    return plotting.finalize(fig, axes)


EXPERIMENT = Experiment(
    "fig6", "relative errors of L-T and of the new algorithm vs translation direction",
    "significant improvement of the new algorithm over L-T (100 trials, 12 points); without "
    "roundoff L-T is exact except at horizontal indexes 0 and 20, special cases Tsai-Huang miss",
    DEFAULTS, COLUMNS, units, summarize, plot)

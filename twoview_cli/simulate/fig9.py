"""Fig. 9 of Weng et al. (1989): relative error of the relative depths vs number of points.

Set-up: the motion of Figs. 7-8 (axis (1, 0.9, 0.8), 5 degrees, T = (0.5, -0.5, -3.0)), rounding
to 256 x 256, 100 trials per number of points.  Error: ``||D_est - D|| / ||D||`` over the
(N, 2) relative depths ``(z'_i, z_i) / ||T||``.

CSV columns: ``n_points, depth_error`` (mean over the trials), ``depth_error_median``.
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, column_map, verdict_head
from .fig7_8 import FIG8_DEFAULTS
from .sweeps import fixed_motion_scene
from .trials import METRICS, nanmean, trial_errors

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("n_points", "depth_error", "depth_error_median")
DEFAULTS = dict(FIG8_DEFAULTS, trials=100)
DEPTH = METRICS.index("depth")


def units(params: dict) -> list[Unit]:
    return [Unit(trial_errors, dict(trials=params["trials"], scene=fixed_motion_scene(params, n)))
            for n in params["n_points"]]


def summarize(params: dict, results: list) -> Finding:
    rows = [(n, float(nanmean(u["errors"][:, 0, DEPTH])), float(np.nanmedian(u["errors"][:, 0, DEPTH])))
            for n, u in zip(params["n_points"], results)]
    e = column_map(COLUMNS, rows)["depth_error"]
    ns = np.array(params["n_points"])
    falls = int(np.sum(np.diff(e) < 0))
    # Rank correlation of the error with n: trial noise makes single steps go up now and then.
    rho = float(np.corrcoef(np.argsort(np.argsort(ns)), np.argsort(np.argsort(e)))[0, 1]) if len(e) > 2 else -1.0
    ok = len(e) > 1 and e[0] > 2 * e[-1] and rho <= -0.6
    verdict = (f"{verdict_head(ok)}: mean relative depth error falls from "
               f"{e[0]:.3g} at {ns[0]} points to {e[-1]:.3g} at {ns[-1]} points "
               f"({e[0] / e[-1]:.1f}x); rank correlation with n {rho:.2f}, lower at {falls} of "
               f"{len(e) - 1} steps.")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def plot(result: ExperimentResult) -> "Figure":
    fig, axes = plotting.panels(1, ["relative depths"], "number of point correspondences",
                                "relative error", f"Fig. 9 - {result.figure}", width=4.5)
    axes[0].plot(result.column("n_points"), result.column("depth_error"), "-o", ms=3, label="mean")
    axes[0].plot(result.column("n_points"), result.column("depth_error_median"), "--", label="median")
    return plotting.finalize(fig, axes)


EXPERIMENT = Experiment(
    "fig9", "relative error of relative depths vs number of points (motion of Fig. 8)",
    "the text states only the set-up (mean relative depth errors, 100 trials); the plotted trend, "
    "as in Fig. 8, is a quick fall of the errors as points are added beyond 8",
    DEFAULTS, COLUMNS, units, summarize, plot)

"""Fig. 10 of Weng et al. (1989): relative errors vs the magnitude of translation.

Set-up (Sec. V-C): 12 points, rotation axis (1, 0, 0), 5 degrees, T = |T| (1, 0, 1) / sqrt 2 with
|T| from 0.5 to 4.5 in 20 evenly spaced values; rounding to 256 x 256; 100 trials each.

CSV columns: ``T_norm, R_error, T_error, depth_error`` (mean relative errors).
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import SWEEP_ERRORS, mean_errors, motion_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("T_norm",) + SWEEP_ERRORS
DEFAULTS = dict(trials=100, n_points=12, axis=(1.0, 0.0, 0.0), angle_deg=5.0, direction=(1.0, 0.0, 1.0),
                t_norms=[float(v) for v in np.linspace(0.5, 4.5, 20)], **SCENE_DEFAULTS)


def units(params: dict) -> list[Unit]:
    d = np.asarray(params["direction"]) / np.linalg.norm(params["direction"])
    return motion_units(params, [(params["axis"], params["angle_deg"], t * d) for t in params["t_norms"]])


def summarize(params: dict, results: list) -> Finding:
    rows = [(t, *mean_errors(u)) for t, u in zip(params["t_norms"], results)]
    R, T, D = columns_of(COLUMNS, rows, SWEEP_ERRORS).T     # mean errors of R, T-hat, depths
    fall_T, fall_D = T[0] / T[-1], D[0] / D[-1]
    flat_R = np.max(R) / np.min(R)
    ok = fall_T > 2 and fall_D > 2 and flat_R <= 2
    verdict = (f"{verdict_head(ok)}: from |T| = {params['t_norms'][0]:.3g} to "
               f"{params['t_norms'][-1]:.3g} the T-hat error falls {fall_T:.1f}x ({T[0]:.3g} -> {T[-1]:.3g}) "
               f"and the depth error {fall_D:.1f}x ({D[0]:.3g} -> {D[-1]:.3g}), while the R error "
               f"stays within a factor {flat_R:.2f} (max/min; {np.min(R):.3g}-{np.max(R):.3g}).")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def plot(result: ExperimentResult) -> "Figure":
    fig, axes = plotting.panels(1, ["errors vs |T|"], "magnitude of translation |T|", "relative error",
                                f"Fig. 10 - {result.figure}", width=4.5, logy=True)
    x = result.column("T_norm")
    for c, lab in zip(SWEEP_ERRORS, ("R", "T", "relative depths")):
        axes[0].plot(x, result.column(c), plotting.STYLES[c.split("_")[0]], marker="o", ms=3, label=lab)
    return plotting.finalize(fig, axes)


EXPERIMENT = Experiment(
    "fig10", "relative errors vs magnitude of translation; axis (1, 0, 0), 5 deg, T along (1, 0, 1)",
    "the errors in R are almost unaffected by the magnitude of translation, while the errors in "
    "translation direction and relative depths drastically decrease as |T| increases",
    DEFAULTS, COLUMNS, units, summarize, plot)

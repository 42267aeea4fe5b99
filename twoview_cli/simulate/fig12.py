"""Fig. 12 of Weng et al. (1989): relative errors vs rotation angle (0 to 30 degrees).

Set-up (Sec. V-C): 12 points, rounding to 256 x 256, 100 trials per angle, three panels:
(a) axis (0, 1, 0)*, T = (1.732, 0, -1.732); (b) axis (0, 0, 1), T = (1.732, 0, -1.732);
(c) axis (1, 1, 1), T = (1.732, 1.732, -1.732).  (*) The OCR lost panel (a)'s axis; (0, 1, 0)
is our choice (override with ``--set axes=...``).  Angles: 21 values, 0 to 30 degrees.

CSV columns: ``panel, axis_x, axis_y, axis_z, T_x, T_y, T_z, angle_deg, R_error, T_error,
depth_error``.
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import PANELS, SWEEP_ERRORS, mean_errors, motion_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("panel", "axis_x", "axis_y", "axis_z", "T_x", "T_y", "T_z", "angle_deg") + SWEEP_ERRORS
DEFAULTS = dict(trials=100, n_points=12, axes=[(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0)],
                translations=[(1.732, 0.0, -1.732), (1.732, 0.0, -1.732), (1.732, 1.732, -1.732)],
                angles_deg=[float(v) for v in np.linspace(0.0, 30.0, 21)], **SCENE_DEFAULTS)


def _panels(params: dict) -> list[tuple]:
    from ..errors import InputError
    if len(params["axes"]) != len(params["translations"]):
        raise InputError(f"fig12 needs one translation per rotation axis, got {len(params['axes'])} "
                         f"axes and {len(params['translations'])} translations")
    return list(zip(PANELS, params["axes"], params["translations"]))


def units(params: dict) -> list[Unit]:
    return motion_units(params, [(ax, a, T) for _, ax, T in _panels(params) for a in params["angles_deg"]])


def summarize(params: dict, results: list) -> Finding:
    rows, k = [], 0
    for p, ax, T in _panels(params):
        for a in params["angles_deg"]:
            rows.append((p, *ax, *T, a, *mean_errors(results[k])))
            k += 1
    arr = columns_of(COLUMNS, rows, SWEEP_ERRORS).reshape(len(params["axes"]), len(params["angles_deg"]), 3)
    spread = np.max(arr, axis=1) / np.min(arr, axis=1)       # (panels, 3)
    ok = bool(np.all(spread <= 2))
    per = "; ".join(f"({p}) {s[0]:.2f}, {s[1]:.2f}, {s[2]:.2f}" for (p, _, _), s in zip(_panels(params), spread))
    verdict = (f"{verdict_head(ok)}: over {params['angles_deg'][0]:g}-"
               f"{params['angles_deg'][-1]:g} degrees the max/min of the mean errors of R, T-hat, depths "
               f"is {per} (not significant: within a factor of 2).")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def plot(result: ExperimentResult) -> "Figure":
    return plotting.sweep_panels(
        result, "angle_deg", "rotation angle (degrees)", f"Fig. 12 - {result.figure}",
        lambda first, p: f"({p}) axis {plotting.vector_text(first, 'axis')}, T {plotting.vector_text(first, 'T')}")


EXPERIMENT = Experiment(
    "fig12", "relative errors vs rotation angle, three axis/translation pairs",
    "errors in R, T-hat and relative depths are not significantly affected by the change of "
    "rotation angle (0 to 30 degrees)", DEFAULTS, COLUMNS, units, summarize, plot)

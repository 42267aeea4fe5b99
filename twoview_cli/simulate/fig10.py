"""Fig. 10 of Weng et al. (1989): relative errors vs the magnitude of translation.

Set-up (Sec. V-C): 12 points, rotation axis (1, 0, 0), 5 degrees, T = |T| (1, 0, 1) / sqrt 2 with
|T| from 0.5 to 4.5 in 20 evenly spaced values; rounding to 256 x 256; 100 trials each.

CSV columns: ``T_norm, R_error, T_error, depth_error`` (mean relative errors).
"""

import numpy as np

from . import plotting
from .core import SCENE_DEFAULTS, SWEEP_ERRORS, Experiment, mean_errors, motion_units

COLUMNS = ("T_norm",) + SWEEP_ERRORS
DEFAULTS = dict(trials=100, n_points=12, axis=(1.0, 0.0, 0.0), angle_deg=5.0, direction=(1.0, 0.0, 1.0),
                t_norms=[float(v) for v in np.linspace(0.5, 4.5, 20)], **SCENE_DEFAULTS)


def units(params):
    d = np.asarray(params["direction"]) / np.linalg.norm(params["direction"])
    return motion_units(params, [(params["axis"], params["angle_deg"], t * d) for t in params["t_norms"]])


def finish(params, results):
    rows = [(t, *mean_errors(u)) for t, u in zip(params["t_norms"], results)]
    a = np.array([r[1:] for r in rows])
    fall_T, fall_D = a[0, 1] / a[-1, 1], a[0, 2] / a[-1, 2]
    flat_R = np.max(a[:, 0]) / np.min(a[:, 0])
    ok = fall_T > 2 and fall_D > 2 and flat_R <= 2
    verdict = (f"{'reproduced' if ok else 'NOT reproduced'}: from |T| = {rows[0][0]:.3g} to "
               f"{rows[-1][0]:.3g} the T-hat error falls {fall_T:.1f}x ({a[0, 1]:.3g} -> {a[-1, 1]:.3g}) "
               f"and the depth error {fall_D:.1f}x ({a[0, 2]:.3g} -> {a[-1, 2]:.3g}), while the R error "
               f"stays within a factor {flat_R:.2f} (max/min; {np.min(a[:, 0]):.3g}-{np.max(a[:, 0]):.3g}).")
    return rows, verdict, ok


def plot(result):
    fig, axes = plotting.panels(1, ["errors vs |T|"], "magnitude of translation |T|", "relative error",
                                f"Fig. 10 - {result.figure}", width=4.5, logy=True)
    x = result.column("T_norm")
    for c, lab in zip(SWEEP_ERRORS, ("R", "T", "relative depths")):
        axes[0].plot(x, result.column(c), plotting.STYLES[c.split("_")[0]], marker="o", ms=3, label=lab)
    return plotting.finish(fig, axes)


EXPERIMENT = Experiment(
    "fig10", "relative errors vs magnitude of translation; axis (1, 0, 0), 5 deg, T along (1, 0, 1)",
    "the errors in R are almost unaffected by the magnitude of translation, while the errors in "
    "translation direction and relative depths drastically decrease as |T| increases",
    DEFAULTS, COLUMNS, units, finish, plot)

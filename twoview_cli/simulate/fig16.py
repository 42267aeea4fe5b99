"""Fig. 16 of Weng et al. (1989): relative errors vs image resolution 2^m x 2^m.

Set-up (Sec. V-C): 12 points, rotation axis (1, 1, 1), 5 degrees; (a) T = (0, 0, -3)
(orthogonal to the image plane), (b) T = (3, 0, 0) (parallel); rounding to 2^m levels,
m = 6..10 (the OCR does not give the range); 100 trials each.

CSV columns: ``panel, T_x, T_y, T_z, m, resolution, R_error, T_error, depth_error``.
"""

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import PANELS, SWEEP_ERRORS, mean_errors, motion_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("panel", "T_x", "T_y", "T_z", "m", "resolution") + SWEEP_ERRORS
DEFAULTS = dict(trials=100, n_points=12, axis=(1.0, 1.0, 1.0), angle_deg=5.0,
                translations=[(0.0, 0.0, -3.0), (3.0, 0.0, 0.0)], m_values=[6, 7, 8, 9, 10],
                **{k: v for k, v in SCENE_DEFAULTS.items() if k not in ("resolution", "rounding")})


def units(params: dict) -> list[Unit]:
    if len(params["m_values"]) < 2:
        raise InputError(f"fig16 compares consecutive resolutions: m_values needs at least two values, "
                         f"got {params['m_values']}")
    return motion_units(params, [(params["axis"], params["angle_deg"], T, {"resolution": 2 ** m})
                                 for T in params["translations"] for m in params["m_values"]])


def summarize(params: dict, results: list) -> Finding:
    rows, k = [], 0
    for p, T in zip(PANELS, params["translations"]):
        for m in params["m_values"]:
            rows.append((p, *T, m, 2 ** m, *mean_errors(results[k])))
            k += 1
    arr = columns_of(COLUMNS, rows, SWEEP_ERRORS).reshape(len(params["translations"]), len(params["m_values"]), 3)
    ratio = arr[:, :-1, :] / arr[:, 1:, :]          # error at 2^m / error at 2^(m+1)
    # Per curve, the geometric mean of the consecutive ratios (= the fitted factor per halving).
    per_curve = np.exp(np.mean(np.log(ratio), axis=1))  # (panels, 3)
    ok = bool(ratio.size and np.all((per_curve >= 1.5) & (per_curve <= 2.7)))
    per = "; ".join(f"({p}) R {g[0]:.2f}, T-hat {g[1]:.2f}, depths {g[2]:.2f}" for p, g in zip(PANELS, per_curve))
    verdict = (f"{verdict_head(ok)}: halving the resolution multiplies the errors "
               f"by (geometric mean over consecutive m) {per} (paper: roughly 2; band 1.5-2.7); single "
               f"consecutive ratios range {ratio.min():.2f}-{ratio.max():.2f} (trial noise).")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def plot(result: ExperimentResult) -> "Figure":
    return plotting.sweep_panels(
        result, "m", "m (resolution 2^m x 2^m)", f"Fig. 16 - {result.figure}",
        lambda first, p: f"({p}) T = {plotting.vector_text(first, 'T')}", ms=3)


EXPERIMENT = Experiment(
    "fig16", "relative errors vs image resolution 2^m x 2^m; axis (1, 1, 1), 5 deg",
    "reducing the resolution by a factor of two roughly doubles the errors", DEFAULTS, COLUMNS,
    units, summarize, plot)

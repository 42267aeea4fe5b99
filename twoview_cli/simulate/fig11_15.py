"""Figs. 11 and 15 of Weng et al. (1989): relative errors vs the direction of translation.

Set-up (Sec. V-C): 12 points, 5 degrees about (a) (1, 0, 0), (b) (0, 1, 0), (c) (0, 0, 1);
|T| = 3, direction turning from (1, 0, 0) (parallel to the image plane, index 0) to (0, 0, 1)
(orthogonal, index 20) in evenly spaced angles; rounding to 256 x 256; 100 trials each.
Fig. 15 repeats Fig. 11 with the image size halved (1) and the object distance doubled (22);
it also runs the Fig. 11 set-up (``reference_*`` parameters) with its own seeds to compare.

Fig. 11 CSV columns: ``panel, axis_x, axis_y, axis_z, index, T_x, T_y, T_z, R_error, T_error,
depth_error``.  Fig. 15 adds ``R_error_ref, T_error_ref, depth_error_ref`` (the Fig. 11 set-up).
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .params import SCENE_DEFAULTS
from .sweeps import PANELS, SWEEP_ERRORS, direction_sweep, mean_errors, motion_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

REF_ERRORS = tuple(f"{c}_ref" for c in SWEEP_ERRORS)
COLUMNS = ("panel", "axis_x", "axis_y", "axis_z", "index", "T_x", "T_y", "T_z") + SWEEP_ERRORS
FIG15_COLUMNS = COLUMNS + REF_ERRORS
FIG11_DEFAULTS = dict(trials=100, n_points=12, axes=[(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)],
                      angle_deg=5.0, t_norm=3.0, n_directions=21, **SCENE_DEFAULTS)
FIG15_DEFAULTS = dict(FIG11_DEFAULTS, image_size=1.0, object_distance=22.0,
                      reference_image_size=2.0, reference_object_distance=11.0)


def _motions(params: dict, extra: dict | None = None) -> list[tuple]:
    Ts = params["t_norm"] * direction_sweep(params["n_directions"], (1, 0, 0), (0, 0, 1))
    return [(ax, params["angle_deg"], T, extra or {}) for ax in params["axes"] for T in Ts]


def fig11_units(params: dict) -> list[Unit]:
    return motion_units(params, _motions(params))


def fig15_units(params: dict) -> list[Unit]:
    ref = dict(image_size=params["reference_image_size"], object_distance=params["reference_object_distance"])
    return motion_units(params, _motions(params)) + motion_units(params, _motions(params, ref))


def _rows(params: dict, results: list) -> list[tuple]:
    Ts = params["t_norm"] * direction_sweep(params["n_directions"], (1, 0, 0), (0, 0, 1))
    rows, k = [], 0
    for p, ax in zip(PANELS, params["axes"]):
        for i, T in enumerate(Ts):
            rows.append((p, *ax, i, *T, *mean_errors(results[k])))
            k += 1
    return rows


def index_ratios(rows: list[tuple], n: int, columns: tuple = COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """Ratios error[index 0] / error[last index] (panels, 3) for R, T, depth, and the mean
    errors (panels, n, 3) they come from."""
    a = columns_of(columns, rows, SWEEP_ERRORS).reshape(-1, n, 3)
    return a[:, 0, :] / a[:, -1, :], a


def fig11_summarize(params: dict, results: list) -> Finding:
    rows = _rows(params, results)
    n = params["n_directions"]
    ratio, _ = index_ratios(rows, n)
    ok_RT = bool(np.all(ratio[:, :2] > 1))
    ok = ok_RT and bool(np.all(ratio[:, 2] > 1))
    per = "; ".join(f"({p}) {ratio[k, 0]:.1f}x, {ratio[k, 1]:.1f}x, {ratio[k, 2]:.1f}x"
                    for k, p in enumerate(PANELS[:len(ratio)]))
    head = "reproduced" if ok else ("reproduced for R and T-hat, NOT for the depths" if ok_RT else "NOT reproduced")
    verdict = (f"{head}: errors at index 0 (T parallel to the image plane) / errors at index {n - 1} "
               f"(orthogonal) for R, T-hat, depths: {per}.")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def fig15_summarize(params: dict, results: list) -> Finding:
    half = len(results) // 2
    rows = _rows(params, results[:half])
    ref = _rows(params, results[half:])
    ref_errors = columns_of(COLUMNS, ref, SWEEP_ERRORS)
    rows = [r + tuple(e) for r, e in zip(rows, ref_errors)]
    n = params["n_directions"]
    a = columns_of(FIG15_COLUMNS, rows, SWEEP_ERRORS).reshape(-1, n, 3)
    b = columns_of(FIG15_COLUMNS, rows, REF_ERRORS).reshape(-1, n, 3)
    worse = a / b                                  # narrow / wide, (panels, n, 3)
    w0, wN = worse[:, 0, :], worse[:, -1, :]
    steeper = (a[:, 0, :] / a[:, -1, :]) / (b[:, 0, :] / b[:, -1, :])
    ok = bool(np.all(np.mean(worse, axis=1) > 1) and np.mean(w0) > np.mean(wN))
    verdict = (f"{verdict_head(ok)}: with the image size halved and the object "
               f"twice as far, the errors are {np.mean(worse):.1f}x those of Fig. 11 on average "
               f"(R, T-hat, depths: {', '.join(f'{v:.1f}x' for v in np.mean(worse, axis=(0, 1)))}); "
               f"{np.mean(w0):.1f}x at index 0 (T parallel to the image plane) vs {np.mean(wN):.1f}x at "
               f"index {n - 1}, so the curves rise {np.mean(steeper):.1f}x more steeply towards index 0.")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def _plot(result: ExperimentResult, fig_no: int, ref: bool = False) -> "Figure":
    return plotting.sweep_panels(
        result, "index", "horizontal index", f"Fig. {fig_no} - {result.figure}",
        lambda first, p: f"({p}) rotation axis {plotting.vector_text(first, 'axis')}", ref=ref)


FIG11 = Experiment(
    "fig11", "relative errors vs direction of translation (|T| = 3), three rotation axes",
    "the errors of R, T-hat and relative depths all significantly decrease as the translation "
    "turns from parallel to orthogonal to the image plane, whatever the rotation axis",
    FIG11_DEFAULTS, COLUMNS, fig11_units, fig11_summarize, lambda r: _plot(r, 11))

FIG15 = Experiment(
    "fig15", "as Fig. 11 with the image size halved and the object distance doubled",
    "compared with Fig. 11 the errors are much larger and increase more drastically as the "
    "horizontal index decreases: a smaller image particularly worsens translations parallel to "
    "the image plane", FIG15_DEFAULTS, FIG15_COLUMNS, fig15_units, fig15_summarize,
    lambda r: _plot(r, 15, ref=True))

"""Pieces several experiments share: the motion sweeps of Figs. 10-16 (units, mean errors,
direction sweeps, panel letters), the fixed motion of Figs. 7-9 and the CRB experiment, and a
rank correlation."""

from collections.abc import Sequence

import numpy as np

from .experiment import Unit
from .params import scene_kwargs
from .trials import METRICS, nanmean, trial_errors

#: Columns of the motion sweeps: mean relative errors of R, T-hat and the relative depths.
SWEEP_ERRORS = ("R_error", "T_error", "depth_error")
#: Panel letters of the multi-panel figures, in order.
PANELS = "abcdefghijklmnopqrstuvwxyz"
#: The motion of Figs. 7-9 (Sec. V-B): axis (1, 0.9, 0.8), 5 degrees, T = (0.5, -0.5, -3.0).
FIG7_MOTION = dict(axis=(1.0, 0.9, 0.8), angle_deg=5.0, T=(0.5, -0.5, -3.0))


def motion_units(params: dict, motions: Sequence[tuple]) -> list[Unit]:
    """One Unit of ``params["trials"]`` trials per (axis, angle_deg, T) in ``motions``; the
    scene parameters come from ``params`` (which may override them per motion via a 4th
    element, a dict)."""
    out = []
    for m in motions:
        axis, angle, T = m[:3]
        extra = m[3] if len(m) > 3 else {}
        scene = scene_kwargs(params, n_points=params["n_points"], axis=tuple(axis),
                             angle_deg=float(angle), T=tuple(float(v) for v in T))
        scene.update(extra)
        out.append(Unit(trial_errors, dict(trials=params["trials"], scene=scene)))
    return out


def fixed_motion_scene(params: dict, n_points: int) -> dict:
    """make_scene keyword arguments for the motion in ``params`` (axis, angle_deg, T) and
    ``n_points`` points: the set-up of Figs. 7-9 and of the CRB experiment."""
    return scene_kwargs(params, n_points=n_points, axis=params["axis"], angle_deg=params["angle_deg"],
                        T=params["T"])


def mean_errors(unit_result: dict, metrics: Sequence[str] = ("R", "T", "depth")) -> tuple:
    """Mean over trials of the named METRICS of the first variant -> tuple of floats."""
    m = nanmean(unit_result["errors"][:, 0, :])
    return tuple(float(m[METRICS.index(k)]) for k in metrics)


def direction_sweep(n: int, start: Sequence[float], end: Sequence[float]) -> np.ndarray:
    """n unit vectors (n, 3) evenly spaced in angle from ``start`` to ``end`` (orthogonal unit (3,)s)."""
    phi = np.linspace(0.0, np.pi / 2, n)
    return np.cos(phi)[:, None] * np.asarray(start, float) + np.sin(phi)[:, None] * np.asarray(end, float)


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation of a, b (n,) over the pairs where neither is NaN (NaN if <= 2)."""
    ok = ~(np.isnan(a) | np.isnan(b))
    ra, rb = np.argsort(np.argsort(a[ok])), np.argsort(np.argsort(b[ok]))
    return float(np.corrcoef(ra, rb)[0, 1]) if ok.sum() > 2 else float("nan")

"""The machinery every experiment shares: parameters, seeds, trials, the process pool, outputs.

An experiment is a set of *units* (one sweep point, or one table cell) of independent trials.
Unit ``k`` of experiment ``name`` draws its scenes from
``SeedSequence(seed, spawn_key=(crc32(name),)).spawn(n_units)[k]``, so the numbers depend on
the seed and the parameters only: not on ``jobs``, nor on which other experiments run with it.
The library stays silent; progress is reported through a callback ``progress(n_done_units)``.
"""

import csv
import io
import math
import re
import zlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import InputError, TwoviewError
from ..motion import ALGORITHMS
from ..synthetic import make_scene
from ..metrics import rel_err_axis_angle, rel_err_depths, rel_err_E, rel_err_R, rel_err_T

#: The scene parameters of Sec. V ("unless stated otherwise").
SCENE_DEFAULTS = dict(object_size=10.0, object_distance=11.0, image_size=2.0, resolution=256,
                      rounding=True)

#: Per-trial metrics returned by :func:`trial_errors`, in this order.
METRICS = ("E", "T", "R", "depth", "axis", "angle")
#: Estimated errors (3.49)-(3.50) returned when ``covariance=True``.
ESTIMATED = ("E_est", "T_est", "R_est")


# ---------------------------------------------------------------------------------------------
# Experiments and results


@dataclass(frozen=True)
class Unit:
    """One independent piece of work: ``worker(seed_sequence, **kwargs)`` -> picklable result."""

    worker: Callable
    kwargs: dict


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    name: the CLI name ("fig6").  figure: the paper's caption, shortened.  claim: the paper's
    stated finding (paraphrase of the OCR text).  defaults: every parameter with its default
    (the Section V set-up); ``trials`` is the trials per unit.  columns: the CSV header.
    units(params) -> list of Unit.  finish(params, unit_results) -> (rows, verdict, reproduced).
    plot(result) -> matplotlib Figure.
    """

    name: str
    figure: str
    claim: str
    defaults: dict
    columns: tuple
    units: Callable
    finish: Callable
    plot: Callable


@dataclass(frozen=True)
class ExperimentResult:
    """What an experiment produced: ``rows`` (list of tuples, one per CSV line, in ``columns``
    order), the resolved ``params``, a ``verdict`` computed from the data and whether the
    paper's finding was ``reproduced``."""

    name: str
    figure: str
    claim: str
    params: dict
    columns: tuple
    rows: list
    verdict: str
    reproduced: bool
    notes: tuple = field(default_factory=tuple)

    def column(self, name, where=None):
        """Values of one column (np.ndarray), optionally for rows where ``where(row_dict)``."""
        k = self.columns.index(name)
        rows = self.rows if where is None else [r for r in self.rows if where(dict(zip(self.columns, r)))]
        return np.array([r[k] for r in rows])


# ---------------------------------------------------------------------------------------------
# Parameters


#: Parameters that must be > 0 (scalars or every element of a list).
_POSITIVE = {"object_size", "object_distance", "image_size", "t_norm", "t_norms", "xz_norm",
             "delta_z", "reference_image_size", "reference_object_distance"}
#: Integer parameters and their minimum.
_INT_MIN = {"trials": 1, "n_points": 8, "resolution": 2, "n_directions": 2, "m_values": 1,
            "n_points_table2": 8, "n_points_table3": 8, "n_points_table4": 8}


def _floats(text):
    try:
        return [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise InputError(f"{text!r} is not a comma-separated list of numbers") from None


def _parse_list(text, integer):
    """``a,b,c`` or ``start:stop:num`` (floats, linspace) or ``a:b`` (integers, inclusive)."""
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)\s*(?::\s*(\d+)\s*)?", text)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if integer and m.group(3) is None:
            if a != int(a) or b != int(b) or b < a:
                raise InputError(f"{text!r}: an integer range a:b needs integers a <= b")
            return list(range(int(a), int(b) + 1))
        if m.group(3) is None or int(m.group(3)) < 1:
            raise InputError(f"{text!r}: a float range is start:stop:count")
        return [float(v) for v in np.linspace(a, b, int(m.group(3)))]
    return _floats(text)


def coerce(key, default, value):
    """Convert an override ``value`` (typed, or the text of ``--set key=value``) to the type of
    ``default``: bool, int, float, 3-vector (tuple), list of numbers, or list of 3-vectors.
    Raises InputError on a malformed or out-of-range value."""
    text = value if isinstance(value, str) else None
    try:
        if isinstance(default, bool):
            if text is None:
                out = bool(value)
            elif text.strip().lower() in ("1", "true", "yes", "on"):
                out = True
            elif text.strip().lower() in ("0", "false", "no", "off"):
                out = False
            else:
                raise InputError(f"{key}: {text!r} is not a boolean (true/false)")
        elif isinstance(default, int):
            f = float(text) if text is not None else value
            if f != int(f):
                raise InputError(f"{key} must be an integer, got {value!r}")
            out = int(f)
        elif isinstance(default, float):
            out = float(text) if text is not None else float(value)
        elif isinstance(default, tuple):
            out = tuple(_floats(text)) if text is not None else tuple(float(v) for v in value)
            if len(out) != len(default):
                raise InputError(f"{key} needs {len(default)} numbers, got {len(out)}")
        elif isinstance(default, list) and default and isinstance(default[0], tuple):
            if text is not None:
                out = [tuple(_floats(part)) for part in text.split(";") if part.strip()]
            else:
                out = [tuple(float(v) for v in vec) for vec in value]
            if not out or any(len(v) != 3 for v in out):
                raise InputError(f"{key} needs 3-vectors separated by ';' (e.g. 1,0,0;0,1,0)")
        elif isinstance(default, list):
            integer = isinstance(default[0], int)
            out = _parse_list(text, integer) if text is not None else list(value)
            if integer:
                if any(float(v) != int(v) for v in out):
                    raise InputError(f"{key} must be integers, got {value!r}")
                out = [int(v) for v in out]
            else:
                out = [float(v) for v in out]
            if not out:
                raise InputError(f"{key} needs at least one value")
        else:   # pragma: no cover - every default is one of the above
            raise InputError(f"{key} cannot be overridden")
    except (TypeError, ValueError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"{key}: cannot read {value!r} as {type(default).__name__}") from None
    _check_range(key, out)
    return out


def _check_range(key, value):
    flat = []
    for v in (value if isinstance(value, (list, tuple)) else [value]):
        flat.extend(v if isinstance(v, tuple) else [v])
    if any(isinstance(v, float) and not math.isfinite(v) for v in flat):
        raise InputError(f"{key} must be finite, got {value!r}")
    if key in _POSITIVE and any(v <= 0 for v in flat):
        raise InputError(f"{key} must be positive, got {value!r}")
    if key in _INT_MIN and any(v < _INT_MIN[key] for v in flat):
        raise InputError(f"{key} must be at least {_INT_MIN[key]}, got {value!r}")
    if isinstance(value, tuple) and key in ("axis", "direction") and not any(flat):
        raise InputError(f"{key} must not be the zero vector")


def resolve_params(experiment, overrides=None):
    """The experiment's defaults with ``overrides`` ({key: value or text}) applied.

    Raises InputError for a key the experiment does not have (naming the valid ones).
    """
    params = dict(experiment.defaults)
    for key, value in (overrides or {}).items():
        if key not in params:
            raise InputError(f"{experiment.name} has no parameter {key!r}; "
                             f"its parameters are: {', '.join(sorted(params))}")
        params[key] = coerce(key, experiment.defaults[key], value)
    return params


def scene_kwargs(params, **motion):
    """make_scene keyword arguments from the scene part of ``params`` plus the motion."""
    kw = {k: params[k] for k in SCENE_DEFAULTS if k in params}
    kw.update(motion)
    return kw


# ---------------------------------------------------------------------------------------------
# Trials


def _metrics(result, scene):
    """The METRICS of one estimate (NaN where undefined)."""
    ax, an = rel_err_axis_angle(result.R, scene.R)
    return (rel_err_E(result.E, scene.E), rel_err_T(result.T, scene.T), rel_err_R(result.R, scene.R),
            rel_err_depths(result.depths, scene.depths), ax, an)


def trial_errors(seed_seq, trials, scene, variants=(("weng", True),), covariance=False):
    """Run ``trials`` Section-V trials and measure the actual (and estimated) relative errors.

    scene: make_scene keyword arguments (n_points, axis, angle_deg, T, object_size, ...).
    variants: (algorithm, rounded) pairs estimated on the *same* scene: rounded=True uses the
      rounded observations, False the exact projections (Fig. 6's "no roundoff" curve).
    covariance: also compute the first-order estimated errors (3.49)-(3.50) of the first
      variant (must be ("weng", True) or ("weng", False)) with sigma = p / sqrt(12).
    Returns {"errors": (trials, len(variants), len(METRICS)), "estimated": (trials, 3) or None};
    an estimate that fails (TwoviewError) leaves NaN.
    """
    from ..motion.covariance import motion_covariance
    rng = np.random.default_rng(seed_seq)
    errs = np.full((trials, len(variants), len(METRICS)), np.nan)
    est = np.full((trials, len(ESTIMATED)), np.nan) if covariance else None
    for t in range(trials):
        s = make_scene(rng=rng, **scene)
        for j, (alg, rounded) in enumerate(variants):
            x1, x2 = (s.x1_obs, s.x2_obs) if rounded else (s.x1_n, s.x2_n)
            try:
                r = ALGORITHMS[alg](x1, x2)
            except TwoviewError:
                continue
            errs[t, j] = _metrics(r, s)
            if covariance and j == 0:
                try:
                    c = motion_covariance(x1, x2, r, sigma=s.sigma)
                except TwoviewError:
                    continue
                est[t] = (c.E_rel, c.T_rel, c.R_rel)
    return {"errors": errs, "estimated": est}


def nanmean(a, axis=0):
    """Mean over trials ignoring failed (NaN) ones; NaN if all failed, without a warning."""
    a = np.asarray(a, dtype=float)
    n = np.sum(~np.isnan(a), axis=axis)
    s = np.nansum(a, axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, s / np.maximum(n, 1), np.nan)


def count_failures(unit_results):
    """Number of trials of the first variant whose estimate failed, over all units."""
    return int(sum(np.isnan(u["errors"][:, 0, 0]).sum() for u in unit_results))


# ---------------------------------------------------------------------------------------------
# Running


def seeds_for(name, seed, n_units):
    """The unit seeds of experiment ``name``: independent of jobs and of other experiments."""
    return np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(name.encode()),)).spawn(n_units)


def _call(unit, seed_seq):
    return unit.worker(seed_seq, **unit.kwargs)


def run_units(units, seed_seqs, jobs=1, progress=None):
    """Run Units (with their seeds) in order, on ``jobs`` processes; -> list of their results."""
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}")
    results = [None] * len(units)
    if jobs == 1 or len(units) <= 1:
        for k, (u, s) in enumerate(zip(units, seed_seqs)):
            results[k] = _call(u, s)
            if progress:
                progress(1)
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    # fork: the children inherit the imported numpy/scipy, so a pool starts in milliseconds.
    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {pool.submit(_call, u, s): k for k, (u, s) in enumerate(zip(units, seed_seqs))}
        try:
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                if progress:
                    progress(1)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return results


def plan(experiment, params, seed):
    """(units, seeds) of one experiment."""
    units = experiment.units(params)
    return units, seeds_for(experiment.name, seed, len(units))


def finish(experiment, params, unit_results):
    """Turn the unit results into an ExperimentResult."""
    rows, verdict, reproduced, *notes = experiment.finish(params, unit_results)
    return ExperimentResult(experiment.name, experiment.figure, experiment.claim, params,
                            tuple(experiment.columns), rows, verdict, bool(reproduced),
                            tuple(notes[0]) if notes else ())


# ---------------------------------------------------------------------------------------------
# Outputs


def _fmt(v):
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "nan" if v != v else format(float(v), ".6g")
    return str(v)


def csv_bytes(result):
    """The CSV text (header = result.columns) of every plotted value."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(result.columns)
    for r in result.rows:
        w.writerow([_fmt(v) for v in r])
    return buf.getvalue()


def verdict_text(result):
    """The <exp>.txt content: verdict first, then the paper's claim, the notes and the
    resolved parameters and package versions that produced it."""
    import matplotlib
    import scipy

    from .. import __version__
    lines = [f"{result.name}: {result.verdict}", "", f"paper ({result.figure}): {result.claim}"]
    lines += [f"note: {n}" for n in result.notes]
    lines += ["", "parameters:"]
    lines += [f"  {k} = {format_param(v)}" for k, v in result.params.items()]
    lines += ["", f"twoview {__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
                  f"matplotlib {matplotlib.__version__}"]
    return "\n".join(lines) + "\n"


def format_param(v):
    if isinstance(v, list):
        return "[" + ", ".join(format_param(x) for x in v) + "]"
    if isinstance(v, tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return _fmt(v)


def png_bytes(fig):
    """Render a matplotlib Figure to PNG bytes (no timestamp metadata)."""
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def write_outputs(experiment, result, out_dir):
    """Write <name>.csv, <name>.png and <name>.txt atomically into out_dir; -> their paths."""
    from pathlib import Path

    from ..fileio import write_bytes_atomic
    out = Path(out_dir)
    paths = {ext: out / f"{result.name}.{ext}" for ext in ("csv", "png", "txt")}
    write_bytes_atomic(paths["csv"], csv_bytes(result))
    write_bytes_atomic(paths["png"], png_bytes(experiment.plot(result)))
    write_bytes_atomic(paths["txt"], verdict_text(result))
    return paths


# ---------------------------------------------------------------------------------------------
# Sweeps over motions (Figs. 10-16)

#: Columns of the motion sweeps: mean relative errors of R, T-hat and the relative depths.
SWEEP_ERRORS = ("R_error", "T_error", "depth_error")


def motion_units(params, motions):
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


def mean_errors(unit_result, metrics=("R", "T", "depth")):
    """Mean over trials of the named METRICS of the first variant -> tuple of floats."""
    m = nanmean(unit_result["errors"][:, 0, :])
    return tuple(float(m[METRICS.index(k)]) for k in metrics)


def direction_sweep(n, start, end):
    """n unit vectors evenly spaced in angle from ``start`` to ``end`` (orthogonal unit (3,)s)."""
    phi = np.linspace(0.0, np.pi / 2, n)
    return np.cos(phi)[:, None] * np.asarray(start, float) + np.sin(phi)[:, None] * np.asarray(end, float)

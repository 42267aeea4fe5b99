"""``twoview simulate``: the experiments of Weng et al. (1989) Sec. V and Tsai & Huang (1984)
Sec. V, one module per figure (or pair of figures), registered by name in EXPERIMENTS.

Each experiment is a plain function of its parameters (the papers' set-ups by default, every
one overridable), a seed and a number of worker processes; it returns an ExperimentResult
(the CSV rows, a verdict computed from them) and writes nothing unless asked
(:func:`write_outputs`).  Deterministic for a given seed, whatever ``jobs``.
"""

from . import fig6, fig7_8, fig9, fig10, fig11_15, fig12, fig13_14, fig16, tsai_huang
from .core import (Experiment, ExperimentResult, csv_bytes, finish, format_param, plan, resolve_params, run_units,
                   verdict_text, write_outputs)
from ..errors import InputError

EXPERIMENTS = {e.name: e for e in (
    fig6.EXPERIMENT, fig7_8.FIG7, fig7_8.FIG8, fig9.EXPERIMENT, fig10.EXPERIMENT, fig11_15.FIG11,
    fig12.EXPERIMENT, fig13_14.FIG13, fig13_14.FIG14, fig11_15.FIG15, fig16.EXPERIMENT,
    tsai_huang.EXPERIMENT)}


def experiment_names(name):
    """["fig6", ...] for a name or "all"; InputError for an unknown one."""
    if name == "all":
        return list(EXPERIMENTS)
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment {name!r}; choose one of: all, {', '.join(EXPERIMENTS)}")
    return [name]


def resolve_all(names, overrides=None, trials=None):
    """{name: params}: the overrides applied to every named experiment that has the parameter
    (all of them must for a single experiment); InputError if a key fits none."""
    overrides = dict(overrides or {})
    if trials is not None:
        overrides["trials"] = trials
    out = {}
    for n in names:
        e = EXPERIMENTS[n]
        mine = {k: v for k, v in overrides.items() if k in e.defaults or len(names) == 1}
        out[n] = resolve_params(e, mine)
    unused = [k for k in overrides if not any(k in EXPERIMENTS[n].defaults for n in names)]
    if unused:
        raise InputError(f"no experiment among {', '.join(names)} has parameter(s) {', '.join(unused)}")
    return out


def run(name, overrides=None, trials=None, seed=0, jobs=1, progress=None):
    """Run experiment ``name`` (or "all") -> list of ExperimentResult, in registry order.

    overrides: {parameter: value or text}; trials: trials per sweep point (default: the
    paper's); seed: the master seed; jobs: worker processes; progress(n) is called as units
    finish, and ``progress.total`` is set to the number of units first if it is settable.
    All experiments' units share one pool, so ``all`` keeps every worker busy.
    """
    names = experiment_names(name)
    params = resolve_all(names, overrides, trials)
    plans = {n: plan(EXPERIMENTS[n], params[n], seed) for n in names}
    units = [u for n in names for u in plans[n][0]]
    seeds = [s for n in names for s in plans[n][1]]
    if progress is not None and hasattr(progress, "start"):
        progress.start(len(units))
    results = run_units(units, seeds, jobs=jobs, progress=progress)
    out, k = [], 0
    for n in names:
        m = len(plans[n][0])
        out.append(finish(EXPERIMENTS[n], params[n], results[k:k + m]))
        k += m
    return out


__all__ = ["EXPERIMENTS", "Experiment", "ExperimentResult", "run", "resolve_params", "run_units",
           "write_outputs", "csv_bytes", "verdict_text", "experiment_names", "format_param"]

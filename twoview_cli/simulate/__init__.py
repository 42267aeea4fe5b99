"""``twoview simulate``: the experiments of Weng et al. (1989) Sec. V and Tsai & Huang (1984)
Sec. V, one module per figure (or pair of figures), registered by name in EXPERIMENTS.

Each experiment is a plain function of its parameters (the papers' set-ups by default, every
one overridable), a seed and a number of worker processes; it returns an ExperimentResult
(the CSV rows, a verdict computed from them) and writes nothing unless asked
(:func:`write_outputs`).  Deterministic for a given seed, whatever ``jobs``.

Modules: experiment (the types), params (defaults, ``--set`` parsing), trials (the Monte
Carlo workers: every call into twoview_cli.motion), execution (seeds, the process pool),
outputs (CSV, PNG, TXT), sweeps (pieces several figures share), registry (EXPERIMENTS), one
module per figure, plotting.
"""

from collections.abc import Callable

from .execution import plan, run_units
from .experiment import Experiment, ExperimentResult, Finding, make_result
from .outputs import csv_bytes, verdict_text, write_outputs
from .params import format_param, resolve_params
from .registry import EXPERIMENTS, experiment_names, resolve_all


def run(name: str, overrides: dict | None = None, trials: int | None = None, seed: int = 0, jobs: int = 1,
        progress: Callable[[int], None] | None = None) -> list[ExperimentResult]:
    """Run experiment ``name`` (or "all") -> list of ExperimentResult, in registry order.

    overrides: {parameter: value or text}; trials: trials per sweep point (default: the
    paper's); seed: the master seed; jobs: worker processes; progress(n) is called as units
    finish, and ``progress.start(total)`` first if it has one.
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
        out.append(make_result(EXPERIMENTS[n], params[n], results[k:k + m]))
        k += m
    return out


__all__ = ["EXPERIMENTS", "Experiment", "ExperimentResult", "Finding", "run", "resolve_params", "run_units",
           "write_outputs", "csv_bytes", "verdict_text", "experiment_names", "resolve_all", "format_param"]

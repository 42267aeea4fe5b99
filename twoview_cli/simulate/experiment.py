"""The types every experiment shares: a unit of work, the registered experiment, what its
summary finds, and the result the outputs are written from."""

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Unit:
    """One independent piece of work: ``worker(seed_sequence, **kwargs)`` -> picklable result."""

    worker: Callable[..., Any]
    kwargs: dict


@dataclass(frozen=True)
class Finding:
    """What an experiment's summary found in its unit results: ``rows`` (one tuple per CSV
    line, in the experiment's column order), the ``verdict`` sentence, whether the paper's
    finding was ``reproduced`` and free-text ``notes``."""

    rows: list
    verdict: str
    reproduced: bool
    notes: tuple = ()


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    name: the CLI name ("fig6").  figure: the paper's caption, shortened.  claim: the paper's
    stated finding (paraphrase of the OCR text).  defaults: every parameter with its default
    (the Section V set-up); ``trials`` is the trials per unit.  columns: the CSV header.
    units(params) -> list of Unit.  summarize(params, unit_results) -> Finding.
    plot(result) -> matplotlib Figure.
    """

    name: str
    figure: str
    claim: str
    defaults: dict
    columns: tuple
    units: Callable[[dict], list]
    summarize: Callable[[dict, list], Finding]
    plot: Callable[["ExperimentResult"], Any]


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

    def column(self, name: str, where: Callable[[dict], bool] | None = None) -> np.ndarray:
        """Values of one column (n_rows,), optionally for rows where ``where(row_dict)``."""
        k = self.columns.index(name)
        rows = self.rows if where is None else [r for r in self.rows if where(dict(zip(self.columns, r)))]
        return np.array([r[k] for r in rows])


def make_result(experiment: Experiment, params: dict, unit_results: list) -> ExperimentResult:
    """Summarise an experiment's unit results into an ExperimentResult.  Silent: NaN means of
    failed trials are reported in the data, not as numpy warnings."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        f = experiment.summarize(params, unit_results)
    return ExperimentResult(name=experiment.name, figure=experiment.figure, claim=experiment.claim,
                            params=params, columns=tuple(experiment.columns), rows=f.rows,
                            verdict=f.verdict, reproduced=bool(f.reproduced), notes=tuple(f.notes))


def columns_of(columns: Sequence[str], rows: Sequence[Sequence], names: Sequence[str]) -> np.ndarray:
    """The named columns of ``rows`` as a float array (len(rows), len(names))."""
    idx = [list(columns).index(n) for n in names]
    return np.array([[r[k] for k in idx] for r in rows], dtype=float).reshape(len(rows), len(idx))


def column_map(columns: Sequence[str], rows: Sequence[Sequence]) -> dict[str, np.ndarray]:
    """{column name: its values (len(rows),)} of ``rows`` in ``columns`` order."""
    return {c: np.array([r[k] for r in rows]) for k, c in enumerate(columns)}


def verdict_head(ok: bool) -> str:
    """"reproduced" or "NOT reproduced"."""
    return "reproduced" if ok else "NOT reproduced"

"""The files of an experiment: ``<name>.csv`` (every plotted value, tables.csv_text),
``<name>.png`` and ``<name>.txt`` (the verdict, the paper's claim, the resolved parameters and
the package versions), built as bytes and written atomically."""

import io
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import write_bytes_atomic
from ..tables import csv_text
from .experiment import Experiment, ExperimentResult
from .params import format_param


def csv_bytes(result: ExperimentResult) -> str:
    """The CSV text (header = result.columns) of every plotted value."""
    return csv_text(result.columns, result.rows, float_format=".6g")


def verdict_text(result: ExperimentResult) -> str:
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


def png_bytes(fig: Any) -> bytes:
    """Render a matplotlib Figure to PNG bytes (no timestamp metadata)."""
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def write_outputs(experiment: Experiment, result: ExperimentResult, out_dir: str | Path) -> dict[str, Path]:
    """Write <name>.csv, <name>.png and <name>.txt atomically into out_dir; -> their paths
    {"csv": ..., "png": ..., "txt": ...}."""
    out = Path(out_dir)
    paths = {ext: out / f"{result.name}.{ext}" for ext in ("csv", "png", "txt")}
    write_bytes_atomic(paths["csv"], csv_bytes(result))
    with warnings.catch_warnings():         # silent: NaN or non-positive values on a log axis
        warnings.simplefilter("ignore")
        png = png_bytes(experiment.plot(result))
    write_bytes_atomic(paths["png"], png)
    write_bytes_atomic(paths["txt"], verdict_text(result))
    return paths

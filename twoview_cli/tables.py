"""The one CSV writer (batch summaries, simulate experiments): named columns, one value format."""

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np


def format_cell(v: Any, float_format: str = ".6g") -> str:
    """A CSV cell: None -> "", booleans lower-case, integers as is, floats with ``float_format``
    (NaN -> "nan"), anything else str()."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "nan" if v != v else format(float(v), float_format)
    return str(v)


def csv_text(columns: Sequence[str], rows: Iterable[Sequence[Any] | Mapping[str, Any]],
             float_format: str = ".6g") -> str:
    """CSV text with header ``columns``; each row a sequence in column order or a mapping by name."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        values = [r[c] for c in columns] if isinstance(r, Mapping) else r
        w.writerow([format_cell(v, float_format) for v in values])
    return buf.getvalue()

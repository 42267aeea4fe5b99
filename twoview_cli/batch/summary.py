"""A batch's summary: ground-truth errors, statistics, and summary.csv / .json / .png (and
report.html) written as one all-or-nothing set."""

import json
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ..errors import OutputError
from .closure import CLOSURE_COLUMNS, TripletSummary
from .record import COLUMNS, PairSummary

SCHEMA = "twoview.batch/1"
#: summary.csv's float format (the batch's own; tables.csv_text defaults to .6g).
FLOAT_FORMAT = ".10g"


def add_ground_truth(summaries: Sequence[PairSummary], gt: Mapping) -> list[PairSummary]:
    """The summaries with rotation_error_deg and translation_error_deg filled for each
    processed pair whose two images are in the ground truth ``gt``
    (ground_truth.load_ground_truth); the others unchanged."""
    from ..ground_truth import pair_errors
    out = []
    for s in summaries:
        if s.status != "failed" and s.R is not None and s.image1 in gt and s.image2 in gt:
            rot, trans = pair_errors(gt, s.image1, s.image2, s.R, s.T)
            s = s.replace(rotation_error_deg=rot, translation_error_deg=trans)
        out.append(s)
    return out


def summarize(summaries: Sequence[PairSummary]) -> dict:
    """Counts, and with ground truth the median and mean errors and how often the actual error
    fell within 1, 2, 3 estimated standard deviations (a missing std counts as infinite)."""
    status = [s.status for s in summaries]
    stats = {"pairs": len(summaries), "ok": status.count("ok"),
             "degenerate": status.count("degenerate"), "failed": status.count("failed"),
             "resumed": sum(bool(s.resumed) for s in summaries)}
    gt = {}
    for key, err, std in (("rotation", "rotation_error_deg", "rotation_std_deg"),
                          ("translation", "translation_error_deg", "translation_std_deg")):
        pairs = [(getattr(s, err), getattr(s, std)) for s in summaries if getattr(s, err) is not None]
        if not pairs:
            continue
        e = np.array([p[0] for p in pairs], float)
        sd = np.array([np.inf if p[1] is None else p[1] for p in pairs], float)
        gt[key] = {"evaluated": len(e), "median_error_deg": float(np.median(e)),
                   "mean_error_deg": float(np.mean(e)),
                   "within_std": {str(k): int(np.sum(e <= k * sd)) for k in (1, 2, 3)}}
    if gt:
        stats["ground_truth"] = gt
    return stats


ALL_COLUMNS = COLUMNS + CLOSURE_COLUMNS


def _rows(summaries: Sequence[PairSummary], triplets: Sequence[TripletSummary]) -> list[dict]:
    return ([{**dict.fromkeys(CLOSURE_COLUMNS), **s.columns()} for s in summaries]
            + [t.columns(ALL_COLUMNS) for t in triplets])


def summary_csv(summaries: Sequence[PairSummary], triplets: Sequence[TripletSummary] = ()) -> str:
    """summary.csv text: header ALL_COLUMNS, one row per pair, then one per closure triplet
    (tables.csv_text, floats .10g)."""
    from ..tables import csv_text
    return csv_text(ALL_COLUMNS, _rows(summaries, triplets), float_format=FLOAT_FORMAT)


def summary_json(summaries: Sequence[PairSummary], stats: dict, meta: Mapping,
                 triplets: Sequence[TripletSummary] = ()) -> str:
    """summary.json text (schema twoview.batch/1): meta, versions, stats, columns, rows."""
    from ..report.json import versions
    doc = {"schema": SCHEMA, **meta, "versions": versions(), "stats": stats,
           "columns": ALL_COLUMNS, "rows": _rows(summaries, triplets)}
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def write_files(files: Mapping[Path, bytes | str]) -> None:
    """Write several files as one set: each into a temporary file beside it, and only when all
    are written, each renamed onto its name.  A failure (disk full) leaves every file as it was
    and no temporary behind.  Raises OutputError."""
    from ..fileio import atomic_path
    current = None
    try:
        with ExitStack() as stack:
            for path, data in files.items():
                current = path
                tmp = stack.enter_context(atomic_path(path))
                tmp.write_bytes(data.encode() if isinstance(data, str) else data)
            current = None
    except OutputError:
        raise
    except OSError as e:
        where = current or next(iter(files), "")
        raise OutputError(f"cannot write {where}: {e.strerror or e}; free some space or choose "
                          "another --out (completed pairs are kept: rerun with --resume)") from e


def write_summary(out: str | Path, summaries: Sequence[PairSummary], stats: dict,
                  meta: Mapping, extra: Mapping[str, bytes | str] | None = None,
                  triplets: Sequence[TripletSummary] = (), html: bool = False) -> dict[str, Path]:
    """Write summary.csv, summary.json, summary.png and, with ``html``, report.html (the batch's
    page: report/batch_html.py) into ``out`` as one set (write_files).
    meta: extra keys for summary.json (folders, pairs, options, ground_truth, ...).
    triplets: closure triplets (rows after the pairs; their stats under stats["closure"]).
    extra: more files of the same set, {file name in out: contents} (e.g. a closure table).
    -> {"csv": path, "json": path, "plot": path, ["html": path,] <each extra file name>: path}."""
    from .plot import summary_png
    out = Path(out)
    paths = {"csv": out / "summary.csv", "json": out / "summary.json", "plot": out / "summary.png"}
    files = {paths["csv"]: summary_csv(summaries, triplets),
             paths["json"]: summary_json(summaries, stats, meta, triplets),
             paths["plot"]: summary_png(summaries, stats.get("closure"))}
    if html:
        from ..report.batch_html import batch_html
        paths["html"] = out / "report.html"
        files[paths["html"]] = batch_html(out, [s.columns() for s in summaries],
                                          [t.columns(ALL_COLUMNS) for t in triplets], stats, meta,
                                          {"summary.png": files[paths["plot"]]})
    for name, data in (extra or {}).items():
        paths[name] = out / name
        files[paths[name]] = data
    write_files(files)
    return paths

"""Writing one pair's outputs (report.json, points.ply, flow.png) into its folder, as a set.

Every file is first written into a hidden staging folder beside the outputs; only when all of
them are complete are they renamed into place, and outputs of an earlier run that this run does
not produce (a points.ply when there are no points now) are removed.  A failure anywhere leaves
the folder as it was: no half-written file, no mix of two runs.
"""

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .errors import OutputError
from .export import write_flow_overlay, write_ply
from .pipeline import PairResult
from .report import to_json

#: Every file a run may write, by report key.
OUTPUT_FILES = {"points": "points.ply", "flow_overlay": "flow.png", "report": "report.json"}


def default_out_dir(image1: str | Path, image2: str | Path) -> Path:
    """``<stem1>__<stem2>`` in the current directory."""
    return Path(f"{Path(image1).stem}__{Path(image2).stem}")


def write_outputs(result: PairResult, out_dir: str | Path, report: dict,
                  record_dir: str | Path | None = None) -> dict[str, Path]:
    """Write report.json, points.ply (when there are points) and flow.png into out_dir as a set
    (see the module docstring).  -> {report key: path}.  ``report["outputs"]`` is filled in.

    record_dir: the folder the report names as the files' location (default out_dir; batch
    writes into a staging folder that is renamed to record_dir when complete).
    Raises OutputError when the folder cannot be written.
    """
    out_dir = Path(out_dir)
    m = result.motion
    names = {k: v for k, v in OUTPUT_FILES.items() if k != "points" or m.points1 is not None}
    report["outputs"] = {k: str(Path(record_dir or out_dir) / v) for k, v in names.items()}
    data = to_json(report)            # serialise first: a bad value fails before any file exists
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".twoview-staging-", dir=out_dir))
    except OSError as e:
        raise OutputError(f"cannot create output directory {out_dir}: {e.strerror or e}; "
                          "choose a writable --out") from e
    try:
        if "points" in names:
            ok = np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
            centres = np.array([[0.0, 0.0, 0.0], -m.R.T @ m.T])
            write_ply(stage / names["points"], m.points1[ok], result.colours[ok], centres)
        write_flow_overlay(stage / names["flow_overlay"], result.overlay, result.overlay_scale,
                           result.x1_px, result.x2_px, result.used)
        (stage / names["report"]).write_text(data)
        umask = os.umask(0)
        os.umask(umask)
        for name in names.values():           # report.json last: it indexes the others
            os.chmod(stage / name, 0o666 & ~umask)
            os.replace(stage / name, out_dir / name)
        for key, name in OUTPUT_FILES.items():
            if key not in names:
                (out_dir / name).unlink(missing_ok=True)
    except BaseException as e:
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        if isinstance(e, OSError):
            raise OutputError(f"cannot write outputs to {out_dir}: {e.strerror or e}") from e
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {k: out_dir / v for k, v in names.items()}

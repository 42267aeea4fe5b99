"""Writing one pair's outputs (report.json, points.ply, flow.png) into its folder."""

from pathlib import Path

import numpy as np

from .errors import OutputError
from .export import write_flow_overlay, write_ply
from .fileio import write_bytes_atomic
from .report import to_json


def default_out_dir(image1, image2):
    """``<stem1>__<stem2>`` in the current directory."""
    return Path(f"{Path(image1).stem}__{Path(image2).stem}")


def write_outputs(result, out_dir, report, record_dir=None):
    """Write report.json, points.ply and flow.png into out_dir, each atomically; if any write
    fails, the files already written by this call are removed.  -> {name: path}.

    record_dir: the folder the report names as the files' location (default out_dir; batch
    writes into a staging folder that is renamed to record_dir when complete)."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create output directory {out_dir}: {e.strerror}; "
                          "choose a writable --out") from e
    m = result.motion
    paths = {"report": out_dir / "report.json", "flow_overlay": out_dir / "flow.png"}
    if m.points1 is not None:
        paths["points"] = out_dir / "points.ply"
    report["outputs"] = {k: str(Path(record_dir or out_dir) / p.name) for k, p in paths.items()}
    written = []
    try:
        if "points" in paths:
            ok = np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
            centres = np.array([[0.0, 0.0, 0.0], -m.R.T @ m.T])
            write_ply(paths["points"], m.points1[ok], result.colours[ok], centres)
            written.append(paths["points"])
        write_flow_overlay(paths["flow_overlay"], result.image1_rgb, result.x1_px,
                           result.x2_px, result.used)
        written.append(paths["flow_overlay"])
        write_bytes_atomic(paths["report"], to_json(report))
        written.append(paths["report"])
    except OSError as e:
        for p in written:
            Path(p).unlink(missing_ok=True)
        raise OutputError(f"cannot write outputs to {out_dir}: {e}") from e
    return paths

"""Writing one pair's outputs (report.json, points.ply, flow.png, report.html unless --no-html,
and on request a COLMAP model in colmap/sparse/0/) into its folder, as a set.

Everything is built in memory first (the PLY's bytes, the COLMAP reconstruction, the report),
then written into a hidden staging folder beside the outputs; only when all of them are
complete are they renamed into place, and outputs of an earlier run that this run does not
produce (a points.ply when there are no points now, a colmap/ folder without --colmap) are
removed.  A failure anywhere leaves the folder as it was: no half-written file, no mix of two
runs.
"""

import os
import shutil
import tempfile
import uuid
from pathlib import Path

import numpy as np

from .errors import OutputError
from .export import CLASS_DTYPE, CloudOptions, prepare_cloud, write_flow_overlay, write_ply
from .pipeline import PairResult
from .report.json import to_json
from .report.threejs import ViewerScripts, viewer_scripts

#: Every file (or folder) a run may write, by report key.
OUTPUT_FILES = {"points": "points.ply", "flow_overlay": "flow.png", "colmap_model": "colmap",
                "report_html": "report.html", "report": "report.json"}
#: Where the model lies inside the colmap folder (COLMAP's and nerfstudio's layout).
COLMAP_MODEL = "sparse/0"


def default_out_dir(image1: str | Path, image2: str | Path) -> Path:
    """``<stem1>__<stem2>`` in the current directory."""
    return Path(f"{Path(image1).stem}__{Path(image2).stem}")


def sample_classes(result: PairResult) -> np.ndarray:
    """The class of every sample for flow.png, (N,) str: "used", else the pipeline's reason
    (PairResult.reason: "out_of_image", "forward_backward", "silhouette", "robust_outlier",
    "off_homography")."""
    return np.where(result.used, "used", result.reason).astype(CLASS_DTYPE)


def _exported_points(result: PairResult, cloud: CloudOptions):
    """-> (Cloud of the valid used points (finite, in front of both cameras), their indices
    into the samples (K,)); (None, None) without structure."""
    m = result.motion
    if m.points1 is None:
        return None, None
    ok = np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
    c = prepare_cloud(m.points1[ok], result.colours[ok], cloud)
    return c, np.flatnonzero(result.used)[np.flatnonzero(ok)[c.keep]]


def write_outputs(result: PairResult, out_dir: str | Path, report: dict,
                  record_dir: str | Path | None = None, cloud: CloudOptions | None = None,
                  colmap: bool | None = None) -> dict[str, Path]:
    """Write report.json, points.ply (when there are points), flow.png, report.html (unless
    RunOptions.html is off: report/html.py) and, with ``colmap``, a COLMAP model (colmap/sparse/0/, binary and text) into out_dir as a set (see the module
    docstring).  -> {report key: path}.  ``report["outputs"]``, ``report["point_cloud"]`` and,
    with ``colmap``, ``report["colmap"]`` are filled in.

    record_dir: the folder the report names as the files' location (default out_dir; batch
    writes into a staging folder that is renamed to record_dir when complete).  cloud: outlier
    removal and normals (Open3D); the COLMAP model holds the same points as the PLY.  Both
    default to the run's options (RunOptions.remove_outliers, normals, colmap).
    Raises OutputError when the folder cannot be written (or Open3D is needed and missing),
    InputError when the calibration has no COLMAP camera model.
    """
    out_dir, o = Path(out_dir), result.options
    cloud = CloudOptions(remove_outliers=o.remove_outliers, normals=o.normals) if cloud is None else cloud
    colmap = o.colmap if colmap is None else colmap
    pc, idx = _exported_points(result, cloud)
    names = {k: v for k, v in OUTPUT_FILES.items()
             if (k != "points" or pc is not None) and (k != "colmap_model" or colmap)
             and (k != "report_html" or o.html)}
    rec_dir = Path(record_dir or out_dir)
    report["outputs"] = {k: str(_where(rec_dir, k, v)) for k, v in names.items()}
    report["point_cloud"] = None if pc is None else {
        "points": len(pc.points), "outliers_removed": pc.outliers if cloud.remove_outliers else None,
        "normals": pc.normals is not None, "camera_centres": 2, "options": cloud.to_dict()}
    report["colmap"] = None
    rec = _colmap(result, report, pc, idx) if colmap else None
    data = to_json(report)            # serialise first: a bad value fails before any file exists
    viewer = viewer_scripts() if o.html else None     # read once per process
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".twoview-staging-", dir=out_dir))
    except OSError as e:
        raise OutputError(f"cannot create output directory {out_dir}: {e.strerror or e}; "
                          "choose a writable --out") from e
    try:
        _stage(stage, names, result, report, data, pc, rec, viewer)
        umask = os.umask(0)
        os.umask(umask)
        for name in names.values():           # report.json last: it indexes the others
            _move_into_place(stage / name, out_dir / name, 0o666 & ~umask)
        for key, name in OUTPUT_FILES.items():
            if key not in names:
                _remove(out_dir / name)
    except BaseException as e:
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            raise OutputError(f"cannot write outputs to {out_dir}: {e.strerror or e}") from e
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {k: _where(out_dir, k, v) for k, v in names.items()}


def _stage(stage: Path, names: dict, result: PairResult, report: dict, data: str, pc, rec,
           viewer: ViewerScripts | None) -> None:
    """Write every output of the set into the staging folder (report.json last)."""
    m = result.motion
    if pc is not None:
        write_ply(stage / names["points"], pc, np.array([[0.0, 0.0, 0.0], -m.R.T @ m.T]))
    name1, name2 = Path(result.image1).name, Path(result.image2).name
    write_flow_overlay(stage / names["flow_overlay"], result.overlay, result.overlay_scale,
                       result.x1_px, result.x2_px, sample_classes(result), result.counts,
                       f"{name1} -> {name2}")
    if viewer is not None:
        _write_html(stage / names["report_html"], stage / names["flow_overlay"], report, pc,
                    viewer)
    if rec is not None:
        from .colmap import write_reconstruction
        write_reconstruction(rec, stage / names["colmap_model"] / COLMAP_MODEL)
    (stage / names["report"]).write_text(data)


def _write_html(path: Path, flow_png: Path, report: dict, pc, viewer: ViewerScripts) -> None:
    """report.html from the staged flow.png and the exported cloud (report/html.py)."""
    from .report.html import run_html
    page = run_html(report, flow_png.read_bytes(), None if pc is None else pc.points,
                    None if pc is None else pc.colours, viewer)
    path.write_text(page, encoding="utf-8")


def _where(folder: Path, key: str, name: str) -> Path:
    """The path a report names for an output: the model folder for the COLMAP model."""
    return folder / name / COLMAP_MODEL if key == "colmap_model" else folder / name


def _colmap(result: PairResult, report: dict, pc, idx):
    """The pair's pycolmap.Reconstruction (the PLY's points), and report["colmap"]."""
    from .colmap import build_reconstruction, colmap_image_names
    root, n1, n2 = colmap_image_names(result.image1, result.image2)
    m = result.motion
    T = m.T if m.T is not None else np.zeros(3)
    pts = np.zeros((0, 3)) if pc is None else pc.points
    cols = np.zeros((0, 3), np.uint8) if pc is None else pc.colours
    sel = np.zeros(0, int) if idx is None else idx
    rec = build_reconstruction((n1, n2), (result.calib1, result.calib2), m.R, T, pts,
                               result.x1_px[sel], result.x2_px[sel], cols)
    err = rec.compute_mean_reprojection_error() if len(pts) else None
    report["colmap"] = {
        "model": report["outputs"]["colmap_model"], "image_path": str(root), "images": [n1, n2],
        "cameras": [c.model.name for _, c in sorted(rec.cameras.items())],
        "points": rec.num_points3D(), "mean_reprojection_error_px": err,
        "convention": "image 1 is the world frame; image 2 cam_from_world = (R, T); "
                      "pixel origin at the corner of the top-left pixel"}
    return rec


def _move_into_place(src: Path, dst: Path, mode: int) -> None:
    """Rename a staged file or folder onto dst (an old folder there is replaced)."""
    if src.is_dir():
        for p in [src, *src.rglob("*")]:
            os.chmod(p, (mode | 0o111) if p.is_dir() else mode)
        if dst.is_dir():
            old = dst.with_name(f".{dst.name}.old-{uuid.uuid4().hex}")
            os.rename(dst, old)
            os.rename(src, dst)
            shutil.rmtree(old, ignore_errors=True)
            return
    else:
        os.chmod(src, mode)
    os.replace(src, dst)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)

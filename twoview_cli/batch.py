"""``twoview batch``: plan the pairs of many image folders, run each through the same
``pipeline.run_pair`` as ``twoview run``, commit each pair's outputs atomically, resume, run on a
local process pool or a Dask cluster, and summarise (with ground truth when given).

Silent like the rest of the library: progress goes through a callback.

Commit protocol (what makes ``--resume`` safe): a pair's files are written into a hidden staging
folder ``OUT/<folder>/.<pair>.partial-*``; the completion marker ``.twoview-complete.json`` (the
pair's summary row and the options that produced it) is written last, and only then is the
staging folder renamed to ``OUT/<folder>/<pair>/``.  A pair folder therefore exists under its
own name only when it is complete; an interrupted run leaves hidden staging folders, which the
next run removes.  A pair whose marker is missing, unreadable or records other options is
redone by ``--resume``.
"""

import json
import os
import re
import shutil
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError, OutputError, TwoviewError

MARKER = ".twoview-complete.json"
SCHEMA = "twoview.batch/1"
IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".ppm", ".pgm", ".webp"}
FOLDER_CALIB = "calib.yaml"

#: Columns of summary.csv (summary.json rows carry the same keys).
COLUMNS = [
    "folder", "image1", "image2", "status", "error", "used",
    "rotation_angle_deg", "rotvec_x", "rotvec_y", "rotvec_z", "t_x", "t_y", "t_z",
    "rotation_std_deg", "rotation_angle_std_deg", "translation_std_deg",
    "E_rel", "T_rel", "R_rel", "image_error_px", "sigma_px", "degenerate",
    "crosscheck_rotation_diff_deg", "crosscheck_translation_diff_deg", "crosscheck_disagrees",
    "rotation_error_deg", "translation_error_deg", "time_s", "resumed", "out_dir",
]


@dataclass(frozen=True)
class PairJob:
    """One pair to process: images of one folder, the folder's calibration, the output folder."""

    folder: str
    image1: Path
    image2: Path
    calib: object          # camera.Calibration (both images)
    out_dir: Path


# ---------------------------------------------------------------- planning

def natural_key(name):
    """Sort key with digit runs compared as numbers: ``img2`` before ``img10``."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def list_images(folder):
    """Image files of ``folder`` (by suffix, hidden files ignored), naturally sorted.  -> [Path]."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder of images")
    files = [p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")
             and p.suffix.lower() in IMAGE_SUFFIXES]
    return sorted(files, key=lambda p: natural_key(p.name))


def parse_pairs(spec):
    """``consecutive`` | ``all`` | ``step=K`` -> ("consecutive", 1) | ("all", 0) | ("step", K)."""
    spec = str(spec).strip().lower()
    if spec == "consecutive":
        return "step", 1
    if spec == "all":
        return "all", 0
    m = re.fullmatch(r"step\s*=\s*(\d+)", spec)
    if m and int(m.group(1)) >= 1:
        return "step", int(m.group(1))
    raise InputError(f"--pairs must be consecutive, all or step=K with K >= 1, got {spec!r}")


def pair_indices(n, spec):
    """Index pairs (i, j), i < j, of n naturally sorted images for a --pairs spec.

    consecutive: (i, i+1); step=K: (i, i+K); all: every i < j.
    """
    kind, k = parse_pairs(spec)
    if kind == "all":
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    return [(i, i + k) for i in range(n - k)]


def plan_batch(dirs, calib_path, out, pairs="consecutive"):
    """Every pair of every folder.  -> [PairJob] in folder order, then pair order.

    dirs: folders of images; a ``calib.yaml`` inside a folder overrides ``calib_path`` (which
    may be None when every folder has one).  Outputs go to ``out/<folder name>/<a>__<b>/``.
    Raises InputError (usage) for a missing folder, a folder with fewer than two images or no
    calibration, two folders with the same name, or two images with the same stem.
    """
    from .camera import read_calibration
    if not dirs:
        raise InputError("give at least one folder of images")
    out, jobs, seen = Path(out), [], {}
    default = read_calibration(calib_path) if calib_path else None
    for d in map(Path, dirs):
        images = list_images(d)
        label = d.resolve().name
        if label in seen:
            raise InputError(f"folders {seen[label]} and {d} have the same name {label!r}; "
                             "their outputs would collide")
        seen[label] = d
        if len(images) < 2:
            raise InputError(f"{d} holds {len(images)} image(s); a sequence needs at least two")
        stems = [p.stem for p in images]
        if len(set(stems)) < len(stems):
            raise InputError(f"{d} holds several images with the same name stem; rename them")
        local = d / FOLDER_CALIB
        cal = read_calibration(local) if local.is_file() else default
        if cal is None:
            raise InputError(f"{d} has no {FOLDER_CALIB} and no --calib was given")
        for i, j in pair_indices(len(images), pairs):
            name = f"{images[i].stem}__{images[j].stem}"
            jobs.append(PairJob(label, images[i], images[j], cal, out / label / name))
    if not jobs:
        raise InputError(f"--pairs {pairs} gives no pair for these folders")
    return jobs


# ---------------------------------------------------------------- one pair

def _row(job, status="failed", error=None):
    row = dict.fromkeys(COLUMNS)
    row.update(folder=job.folder, image1=job.image1.name, image2=job.image2.name, status=status,
               error=error, resumed=False, out_dir=str(job.out_dir))
    return row


def row_from_report(job, report):
    """The summary row of a processed pair, from its JSON report (one source for both)."""
    m, e, x = report["motion"], report["estimated_errors"], report["crosscheck"] or {}
    degenerate = bool(e["degenerate"])
    row = _row(job, "degenerate" if degenerate else "ok",
               "; ".join(report["warnings"]) if degenerate else None)
    rv, t = m["rotation_vector_rad"], m["translation_direction"] or [None] * 3
    row.update(used=report["correspondences"]["used"], rotation_angle_deg=m["rotation_angle_deg"],
               rotvec_x=rv[0], rotvec_y=rv[1], rotvec_z=rv[2], t_x=t[0], t_y=t[1], t_z=t[2],
               rotation_std_deg=e["rotation_std_deg"],
               rotation_angle_std_deg=e["rotation_angle_std_deg"],
               translation_std_deg=e["translation_direction_std_deg"],
               E_rel=e["E_rel"], T_rel=e["T_rel"], R_rel=e["R_rel"],
               image_error_px=report["image_error"]["pixels"], sigma_px=e["sigma_px"],
               degenerate=degenerate,
               crosscheck_rotation_diff_deg=x.get("rotation_diff_deg"),
               crosscheck_translation_diff_deg=x.get("translation_diff_deg"),
               crosscheck_disagrees=x.get("disagrees"))
    return row


def process_pair(job, options, cv_threads=None):
    """Run one pair and commit its outputs.  Never raises for a bad pair: the returned row has
    status ``ok``, ``degenerate`` (outputs written) or ``failed`` (reason in ``error``, no
    outputs).  Runs in worker processes (local pool or Dask): arguments are picklable.

    cv_threads: OpenCV threads for this process (None: leave OpenCV's default).
    """
    from .outputs import write_outputs
    from .pipeline import run_pair
    from .report import build_report
    if cv_threads:
        import cv2
        cv2.setNumThreads(int(cv_threads))
    t0 = time.perf_counter()
    try:
        result = run_pair(job.image1, job.image2, job.calib, None, options)
        report = build_report(result)
        row = row_from_report(job, report)

        def write(stage):
            write_outputs(result, stage, report, record_dir=job.out_dir)
            row["time_s"] = time.perf_counter() - t0
            marker = {"schema": SCHEMA, "row": row, "options": options.to_dict()}
            _write_json(stage / MARKER, marker)

        commit_pair(job.out_dir, write)
    except TwoviewError as e:
        row = _row(job, "failed", str(e))
    except Exception as e:      # isolate the pair: one bad pair must not stop the batch
        row = _row(job, "failed", f"internal error: {type(e).__name__}: {e}")
    if row["status"] == "failed":
        shutil.rmtree(job.out_dir, ignore_errors=True)     # never leave stale results behind
        row["time_s"] = time.perf_counter() - t0
    return row


def commit_pair(out_dir, write):
    """Call ``write(stage)`` on a fresh hidden staging folder beside ``out_dir``, then rename it
    onto ``out_dir`` (replacing an older one).  Nothing is left under ``out_dir``'s name if
    ``write`` fails or the process dies before the rename."""
    out_dir = Path(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    except OSError as e:
        raise OutputError(f"cannot create {out_dir.parent}: {e.strerror or e}") from e
    try:
        write(stage)
        if out_dir.exists():
            old = out_dir.parent / f".{out_dir.name}.old-{uuid.uuid4().hex}"
            os.rename(out_dir, old)
            os.rename(stage, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(stage, out_dir)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def completed_row(job, options):
    """The stored row of a complete pair made with the same options, or None (redo it)."""
    try:
        marker = json.loads((job.out_dir / MARKER).read_text())
        if marker.get("schema") != SCHEMA or marker.get("options") != options.to_dict():
            return None
        row = {k: marker["row"].get(k) for k in COLUMNS}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    row.update(resumed=True, out_dir=str(job.out_dir))
    return row


def remove_stale_staging(jobs):
    """Remove hidden staging/old folders left by interrupted runs in the batch's folders."""
    for parent in {j.out_dir.parent for j in jobs}:
        if parent.is_dir():
            for p in parent.iterdir():
                if p.is_dir() and p.name.startswith(".") and (".partial-" in p.name or ".old-" in p.name):
                    shutil.rmtree(p, ignore_errors=True)


# ---------------------------------------------------------------- many pairs

def run_batch(jobs, options, mode="new", n_jobs=1, scheduler=None, progress=None, cv_threads=None):
    """Process every job.  -> rows (dicts with COLUMNS) in job order.

    mode: "new" (refuse to touch existing pair folders), "resume" (skip complete pairs made
    with the same options, redo the rest) or "overwrite" (redo all; old results are replaced
    pair by pair, only when the new one is complete).
    n_jobs: worker processes (1: in this process).  scheduler: None, "local" (a Dask
    LocalCluster of n_jobs single-threaded workers) or a Dask scheduler address; Dask workers
    must see the same file system paths (images and OUT).
    progress: callable(row, done, total) after each pair (resumed pairs first).
    cv_threads: OpenCV threads per worker (default: cores // n_jobs with a pool or local
    cluster, OpenCV's own default in this process, untouched on a remote cluster).
    Every pair is seeded the same way whatever the order or worker (RunOptions.seed is reset
    before its RANSAC), so results do not depend on n_jobs or the scheduler.
    """
    if mode not in ("new", "resume", "overwrite"):
        raise InputError(f"mode must be new, resume or overwrite, got {mode!r}")
    if mode == "new":
        existing = [j.out_dir for j in jobs if j.out_dir.exists()]
        if existing:
            raise InputError(f"{existing[0]} already exists ({len(existing)} pair folder(s)); "
                             "use --resume to skip completed pairs or --overwrite to redo them")
    for folder in {j.out_dir.parent for j in jobs}:        # an unwritable OUT is a usage error
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
        except OSError as e:
            raise OutputError(f"cannot write into {folder}: {e.strerror or e}; choose a writable --out") from e
    remove_stale_staging(jobs)
    rows = [completed_row(j, options) if mode == "resume" else None for j in jobs]
    todo = [i for i, r in enumerate(rows) if r is None]
    total, done = len(jobs), 0
    say = progress or (lambda row, done, total: None)
    for r in rows:
        if r is not None:
            done += 1
            say(r, done, total)
    for i, row in _execute([jobs[i] for i in todo], options, n_jobs, scheduler, cv_threads):
        rows[todo[i]] = row
        done += 1
        say(row, done, total)
    return rows


def _execute(jobs, options, n_jobs, scheduler, cv_threads):
    """Yield (index into jobs, row) as pairs finish."""
    if not jobs:
        return
    if scheduler is not None:
        yield from _execute_dask(jobs, options, n_jobs, scheduler, cv_threads)
    elif n_jobs <= 1:
        for i, job in enumerate(jobs):
            yield i, process_pair(job, options, cv_threads)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed
        threads = cv_threads or max(1, (os.cpu_count() or 1) // n_jobs)
        # spawn: a forked child of a process that already ran OpenCV's thread pool can hang.
        with ProcessPoolExecutor(n_jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(process_pair, job, options, threads): i for i, job in enumerate(jobs)}
            try:
                for f in as_completed(futures):
                    yield futures[f], f.result()
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise


def _execute_dask(jobs, options, n_jobs, scheduler, cv_threads):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise InputError("--scheduler needs Dask: pip install 'twoview[dask]'") from e
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=max(1, n_jobs), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(f"cannot connect to the Dask scheduler {scheduler!r}: {e}") from e
    threads = cv_threads or (max(1, (os.cpu_count() or 1) // max(1, n_jobs)) if cluster else None)
    try:
        futures = [client.submit(process_pair, job, options, threads, pure=False,
                                 key=f"twoview-{i}-{uuid.uuid4().hex}") for i, job in enumerate(jobs)]
        index = {f.key: i for i, f in enumerate(futures)}
        for f in as_completed(futures):
            yield index[f.key], f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------- ground truth and summary

def add_ground_truth(rows, gt):
    """Fill rotation_error_deg and translation_error_deg of each row whose two images are in
    the ground truth ``gt`` (ground_truth.load_ground_truth), in place."""
    from .ground_truth import relative_motion
    from .metrics import rotation_error_deg, translation_error_deg
    from .motion.linalg import rotation_exp
    for row in rows:
        if row["status"] == "failed" or row["image1"] not in gt or row["image2"] not in gt:
            continue
        R_gt, T_gt = relative_motion(gt, row["image1"], row["image2"])
        R = rotation_exp(np.array([row["rotvec_x"], row["rotvec_y"], row["rotvec_z"]]))
        row["rotation_error_deg"] = rotation_error_deg(R, R_gt)
        if row["t_x"] is not None:
            row["translation_error_deg"] = translation_error_deg(
                np.array([row["t_x"], row["t_y"], row["t_z"]]), T_gt)
    return rows


def summarize(rows):
    """Counts, and with ground truth the median and mean errors and how often the actual error
    fell within 1, 2, 3 estimated standard deviations.  -> dict."""
    status = [r["status"] for r in rows]
    stats = {"pairs": len(rows), "ok": status.count("ok"), "degenerate": status.count("degenerate"),
             "failed": status.count("failed"), "resumed": sum(bool(r["resumed"]) for r in rows)}
    gt = {}
    for key, err, std in (("rotation", "rotation_error_deg", "rotation_std_deg"),
                          ("translation", "translation_error_deg", "translation_std_deg")):
        pairs = [(r[err], r[std]) for r in rows if r[err] is not None]
        if not pairs:
            continue
        e = np.array([p[0] for p in pairs])
        s = np.array([np.inf if p[1] is None else p[1] for p in pairs])
        gt[key] = {"evaluated": len(e), "median_error_deg": float(np.median(e)),
                   "mean_error_deg": float(np.mean(e)),
                   "within_std": {str(k): int(np.sum(e <= k * s)) for k in (1, 2, 3)}}
    if gt:
        stats["ground_truth"] = gt
    return stats


def _write_json(path, obj):
    from .fileio import write_bytes_atomic
    write_bytes_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def summary_csv(rows):
    """summary.csv text: header COLUMNS, one row per pair."""
    import csv
    import io
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_csv_value(r[c]) for c in COLUMNS])
    return buf.getvalue()


def write_summary(out, rows, stats, meta):
    """Write summary.csv, summary.json and summary.png into ``out`` (each atomically).
    meta: extra keys for summary.json (options, pairs, ground_truth, ...).  -> {name: path}."""
    from .fileio import write_bytes_atomic
    from .report import versions
    out = Path(out)
    paths = {"csv": out / "summary.csv", "json": out / "summary.json", "plot": out / "summary.png"}
    write_bytes_atomic(paths["csv"], summary_csv(rows))
    _write_json(paths["json"], {"schema": SCHEMA, **meta, "versions": versions(),
                                "stats": stats, "columns": COLUMNS, "rows": rows})
    plot_summary(paths["plot"], rows)
    return paths


def plot_summary(path, rows):
    """summary.png: per pair the rotation angle, the estimated errors of R and T-hat (with the
    actual errors when ground truth is known) and the image error; failed pairs are shaded
    red and degenerate ones orange."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .fileio import atomic_path

    def col(key):
        return np.array([np.nan if r[key] is None else float(r[key]) for r in rows])

    x = np.arange(len(rows))
    fig, ax = plt.subplots(3, 1, figsize=(max(6.0, 0.25 * len(rows) + 3), 7.5), sharex=True)
    ax[0].plot(x, col("rotation_angle_deg"), "o-", color="C0")
    ax[0].set_ylabel("rotation angle (deg)")
    ax[1].semilogy(x, col("rotation_std_deg"), "o-", color="C1", label="R estimated std")
    ax[1].semilogy(x, col("translation_std_deg"), "s-", color="C2", label="T̂ estimated std")
    if any(r["rotation_error_deg"] is not None for r in rows):
        ax[1].semilogy(x, col("rotation_error_deg"), "x", color="C1", label="R actual error")
        ax[1].semilogy(x, col("translation_error_deg"), "+", color="C2", label="T̂ actual error")
    ax[1].set_ylabel("error (deg)")
    ax[1].legend(fontsize=7, ncol=2)
    ax[2].plot(x, col("image_error_px"), "o-", color="C3")
    ax[2].set_ylabel("image error (px)")
    for i, r in enumerate(rows):
        if r["status"] != "ok":
            for a in ax:
                a.axvspan(i - 0.5, i + 0.5, color="red" if r["status"] == "failed" else "orange",
                          alpha=0.25, lw=0)
    if len(rows) <= 60:
        ax[2].set_xticks(x, [f"{r['folder']}/{Path(r['image1']).stem}-{Path(r['image2']).stem}"
                             for r in rows], rotation=90, fontsize=6)
    ax[2].set_xlabel("pair (red: failed, orange: degenerate)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)

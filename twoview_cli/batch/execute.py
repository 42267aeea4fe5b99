"""Running a batch's pairs: one pair (``process_pair``, picklable for worker processes), and
many on this process, the local process pool (``parallel.map_unordered``) or a Dask cluster."""

import os
import tempfile
from contextlib import contextmanager
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import ImageSizeError, InputError, OutputError, TwoviewError
from ..run_options import RunOptions
from .commit import commit_pair, completed_summary, remove_stale_staging, write_marker
from .plan import PairJob
from .record import PairSummary

MODES = ("new", "resume", "overwrite")
#: What a batch pair whose images differ in size needs (batch has no --calib2).
SIZE_REMEDY = ("a batch uses one calibration per folder (--calib, or a calib.yaml inside it): "
               "put each camera's images in a folder of their own with that camera's calib.yaml")
#: Upper bound of --jobs and --threads (a C int for OpenCV; far above any machine's cores).
MAX_WORKERS = 1024

Progress = Callable[[PairSummary, int, int], None]
#: More files of a pair's set: called with (PairResult, staging folder).
ExtraOutput = Callable[[Any, Path], None]


def process_pair(job: PairJob, options: RunOptions, cv_threads: int | None = None,
                 extra_output: ExtraOutput | None = None) -> PairSummary:
    """Run one pair through ``pipeline.run_pair`` and commit its outputs.

    A bad pair never raises: a TwoviewError, an OpenCV error (cv2.error), an OSError or a
    MemoryError of its run returns a "failed" summary (reason in ``error``) and leaves the
    pair's folder as it was, so an earlier complete result survives a failed redo.  Anything
    else is a bug and propagates (the CLI: exit 1, its traceback under --debug).  Raises
    OutputError when the outputs cannot be written (disk full, unwritable OUT): that stops the
    batch, since every later pair would fail the same way.  Runs in worker processes (local pool
    or Dask): arguments and result are picklable.  cv_threads: OpenCV threads for this process
    (None: leave OpenCV's default).  extra_output: a picklable function called as
    ``extra_output(result, stage)`` to write more files of the set before the marker (the
    matches of ``--reconstruct``: reconstruction.matches.write_matches).
    """
    from ..outputs import write_outputs
    from ..pipeline import run_pair
    from ..report import build_report
    t0 = time.perf_counter()
    names = {"folder": job.folder, "image1": job.image1.name, "image2": job.image2.name,
             "out_dir": str(job.out_dir)}

    def failed(error: str) -> PairSummary:
        if job.out_dir.exists():
            error += f" (the earlier result in {job.out_dir} is kept)"
        return PairSummary.failed(**names, error=error, time_s=time.perf_counter() - t0)

    import cv2
    try:
        if cv_threads:
            cv2.setNumThreads(int(cv_threads))
        result = run_pair(job.image1, job.image2, job.calib, None, options,
                          points1_px=job.points1_px)
        report = build_report(result)
        summary = PairSummary.from_report(report, **names)
    except ImageSizeError as e:
        return failed(f"{e.sizes}; {SIZE_REMEDY}")
    except TwoviewError as e:
        return failed(str(e))
    except (cv2.error, OSError, MemoryError) as e:    # the pair's input, not our code
        return failed(f"{type(e).__name__}: {' '.join(str(e).split())}")

    def write(stage):
        write_outputs(result, stage, report, record_dir=job.out_dir)
        if extra_output is not None:
            extra_output(result, stage)
        done = summary.replace(time_s=time.perf_counter() - t0)
        write_marker(stage, done, options, job.calib)
        return done

    stop = "; the batch stopped, completed pairs are kept: rerun with --resume"
    try:
        return commit_pair(job.out_dir, write)
    except OutputError as e:
        raise OutputError(f"{e}{stop}") from e
    except TwoviewError as e:
        return failed(str(e))
    except OSError as e:
        raise OutputError(f"cannot write {job.out_dir}: {e.strerror or e}{stop}") from e


def check_workers(n_jobs: int, cv_threads: int | None, scheduler: str | None) -> None:
    """Raise InputError unless 1 <= n_jobs <= MAX_WORKERS, cv_threads is None or in the same
    range, and scheduler is None, "local" or a non-empty address."""
    for name, v in (("jobs", n_jobs), ("threads", cv_threads)):
        if v is None and name == "threads":
            continue
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_WORKERS:
            raise InputError(f"--{name} must be an integer from 1 to {MAX_WORKERS}, got {v!r}")
    if scheduler is not None and not str(scheduler).strip():
        raise InputError("--scheduler must be 'local' or a Dask scheduler address such as "
                         "tcp://host:8786")


def run_batch(jobs: Sequence[PairJob], options: RunOptions, mode: str = "new", n_jobs: int = 1,
              scheduler: str | None = None, progress: Progress | None = None,
              cv_threads: int | None = None, extra_output: ExtraOutput | None = None,
              pool=None) -> list[PairSummary]:
    """Process every job.  -> one PairSummary per job, in job order.

    The caller holds ``lock.batch_lock(OUT)`` (the CLI does), so no other batch cleans up or
    writes the same folders.  mode: "new" (refuse existing pair folders), "resume" (skip pairs
    complete with the same options and calibration, redo the rest) or "overwrite" (redo all; an
    old result is replaced only by a complete new one).  n_jobs: worker processes (1: in this
    process).  scheduler: None, "local" (a Dask LocalCluster of n_jobs single-threaded
    workers) or a Dask scheduler address; Dask workers must see the same file system paths
    (images and OUT).  progress: callable(summary, done, total) after each pair (resumed pairs
    first).  cv_threads: OpenCV threads per worker (default: cores // workers with a pool or
    local cluster, OpenCV's own default in this process, untouched on a remote cluster).
    Every pair is seeded the same way whatever the order or worker (RunOptions.seed is reset
    before its RANSAC), so results do not depend on n_jobs or the scheduler.
    extra_output: more files of every pair's set (process_pair).  pool: a
    parallel.worker_pool of n_jobs workers to run on (kept open for the next call).
    Raises InputError (usage) or OutputError (OUT cannot be written: completed pairs are kept).
    """
    if mode not in MODES:
        raise InputError(f"mode must be new, resume or overwrite, got {mode!r}")
    check_workers(n_jobs, cv_threads, scheduler)
    folders = {j.out_dir.parent for j in jobs}
    for folder in folders:        # an unwritable OUT is a usage error
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
        except OSError as e:
            raise OutputError(f"cannot write into {folder}: {e.strerror or e}; "
                              "choose a writable --out") from e
    remove_stale_staging(folders)       # first: it may put back a complete old result
    if mode == "new":
        existing = [j.out_dir for j in jobs if j.out_dir.exists()]
        if existing:
            raise InputError(f"{existing[0]} already exists ({len(existing)} pair folder(s)); "
                             "use --resume to skip completed pairs or --overwrite to redo them")
    summaries = [completed_summary(j, options) if mode == "resume" else None for j in jobs]
    todo = [i for i, s in enumerate(summaries) if s is None]
    total, done = len(jobs), 0
    say = progress or (lambda summary, done, total: None)
    for s in summaries:
        if s is not None:
            done += 1
            say(s, done, total)
    for k, s in _execute([jobs[i] for i in todo], options, n_jobs, scheduler, cv_threads,
                         extra_output, pool):
        summaries[todo[k]] = s
        done += 1
        say(s, done, total)
    return summaries


def _execute(jobs: list[PairJob], options: RunOptions, n_jobs: int, scheduler: str | None,
             cv_threads: int | None, extra_output: ExtraOutput | None = None,
             pool=None) -> Iterator[tuple[int, PairSummary]]:
    """Yield (index into jobs, summary) as pairs finish (on ``pool`` when given)."""
    if not jobs:
        return
    n = max(1, min(n_jobs, len(jobs)))          # no idle workers to start
    if scheduler is not None:
        yield from _execute_dask(jobs, options, n, scheduler, cv_threads, extra_output)
        return
    from ..parallel import map_unordered
    if pool is not None:
        n = n_jobs                              # the pool's workers, whatever this call's size
    threads = cv_threads or (max(1, (os.cpu_count() or 1) // n) if n > 1 else None)
    # spawn: a forked child of a process that already ran OpenCV's thread pool can hang.
    with _blas_threads(threads if n > 1 else None):
        yield from map_unordered(process_pair, [(job, options, threads, extra_output)
                                                  for job in jobs], jobs=n,
                                 start_method="spawn", pool=pool,
                                 crashed=lambda k: crashed_summary(jobs[k]))


def crashed_summary(job: PairJob) -> PairSummary:
    """The "failed" row of a pair whose worker process died twice (parallel.map_unordered
    restarts the pool once): a crash in a native library, not the pair's input."""
    error = ("its worker process died twice (a crash inside OpenCV or another native library, "
             "not an error in the images); rerun with --resume")
    if job.out_dir.exists():
        error += f" (the earlier result in {job.out_dir} is kept)"
    return PairSummary.failed(folder=job.folder, image1=job.image1.name, image2=job.image2.name,
                              out_dir=str(job.out_dir), error=error)


@contextmanager
def _blas_threads(threads: int | None):
    """While the block runs, new processes start with ``threads`` BLAS / OpenMP threads
    (OpenBLAS otherwise starts one per core in every worker: n workers x cores threads that
    compete for the cores).  None: the environment as it is.  Workers read it at start-up."""
    names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in names}
    if threads is not None:
        for k in names:
            os.environ.setdefault(k, str(threads))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _process_pair_or_error(job: PairJob, options: RunOptions, cv_threads: int | None,
                           extra_output: ExtraOutput | None = None) -> PairSummary | OutputError:
    """process_pair returning its OutputError instead of raising it (a Dask task that raises
    makes the worker log a traceback; the driver re-raises it as one line)."""
    try:
        return process_pair(job, options, cv_threads, extra_output)
    except OutputError as e:
        return e


def _execute_dask(jobs: list[PairJob], options: RunOptions, n: int, scheduler: str,
                  cv_threads: int | None, extra_output: ExtraOutput | None = None
                  ) -> Iterator[tuple[int, PairSummary]]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise InputError("--scheduler needs Dask: pip install 'twoview[dask]'") from e
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(f"cannot connect to the Dask scheduler {scheduler!r}: {e}") from e
    threads = cv_threads or (max(1, (os.cpu_count() or 1) // n) if cluster else None)
    try:
        futures = [client.submit(_process_pair_or_error, job, options, threads, extra_output,
                                 pure=False, key=f"twoview-{i}-{uuid.uuid4().hex}")
                   for i, job in enumerate(jobs)]
        index = {f.key: i for i, f in enumerate(futures)}
        for f in as_completed(futures):
            result = f.result()
            if isinstance(result, OutputError):
                raise result
            yield index[f.key], result
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

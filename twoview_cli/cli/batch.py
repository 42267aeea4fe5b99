"""``twoview batch DIR... --out OUT``."""

import logging
import os
import sys

import click

from .combinations import check_combinations
from .options import build_run_options, run_options

log = logging.getLogger("twoview")

EXIT_SOME_FAILED = 4
EXIT_INTERRUPTED = 130


@click.command()
@click.argument("dirs", nargs=-1, required=True, type=click.Path(file_okay=False))
@click.option("--calib", type=click.Path(dir_okay=False), default=None,
              help="Calibration of every folder without its own calib.yaml.")
@click.option("-o", "--out", required=True, type=click.Path(file_okay=False),
              help="Output folder: OUT/<folder>/<img1>__<img2>/ per pair, OUT/summary.*.")
@click.option("--pairs", default="consecutive", show_default=True,
              help="consecutive, all, step=K (image i with image i+K) or window=K (image i with "
                   "each of the K after it).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Pairs processed in parallel (worker processes).")
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="OpenCV threads per worker [default: cores / jobs].")
@click.option("--resume", is_flag=True,
              help="Skip pairs already complete (made with the same options and calibration).")
@click.option("--overwrite", is_flag=True,
              help="Redo every pair; an old result is replaced only when its redo succeeds.")
@click.option("--ground-truth", type=click.Path(dir_okay=False), default=None,
              help="cameras.json (world-to-camera K, R, t per image name) to evaluate against.")
@click.option("--scheduler", default=None, metavar="ADDRESS|local",
              help="Run on a Dask cluster (tcp://host:8786) or a local one (needs twoview[dask]).")
@click.option("--closure", is_flag=True,
              help="Also run the pairs (i, i+2) and check the error bars without ground truth: "
                   "every triplet whose three pairs ran (i, i+1, i+2; more with window=K or "
                   "all) must close (R02 = R12 R01, coplanar baselines).")
@click.option("--reconstruct", is_flag=True,
              help="Also build one COLMAP model per folder from its pairs, on pycolmap's mapper "
                   "(adds the pairs (i, i+2)): OUT/<folder>/reconstruction/.")
@click.option("--mapper", type=click.Choice(["global", "incremental"]), default="global",
              show_default=True, help="--reconstruct: GLOMAP's global mapper or COLMAP's "
                                      "incremental one.")
@click.option("--link/--no-link", default=True, show_default=True,
              help="--reconstruct: run the pairs of image k after those ending in k and sample "
                   "it where they landed (long tracks); --no-link runs every pair at once.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@run_options
@click.pass_context
def batch(ctx: click.Context, dirs: tuple[str, ...], calib: str | None, out: str, pairs: str,
          jobs: int, threads: int | None, resume: bool, overwrite: bool, ground_truth: str | None,
          scheduler: str | None, closure: bool, reconstruct: bool, mapper: str, link: bool,
          quiet: bool, **kw) -> None:
    """Motion between the pairs of image sequences, one folder per sequence.

    Images of each DIR are sorted naturally (img2 before img10); a calib.yaml inside a DIR
    overrides --calib.  Every pair goes through the same pipeline as `twoview run` and gets
    the same files in OUT/<folder>/<img1>__<img2>/, committed atomically with a completion
    marker.  OUT/summary.csv, summary.json, summary.png and report.html (one page: the table,
    the plots, each pair's thumbnail linking to its own report.html; --no-html skips it) list
    every pair.  A failed pair
    (corrupt image, too few correspondences, degenerate configuration) is recorded with its
    reason and the others go on.  Exit code 0 when every pair succeeded, 4 when some failed,
    2 for usage errors and output errors (OUT unwritable or full: the batch stops, completed
    pairs are kept; OUT in use by another batch), 130 when interrupted (rerun with --resume).
    """
    from ..batch import add_ground_truth, batch_lock, plan_batch, summarize, write_summary
    from ..batch.closure import triplets
    from ..ground_truth import load_ground_truth

    mode, options = _checked_options(ctx, resume, overwrite, jobs, threads, scheduler, kw)
    gt = load_ground_truth(ground_truth) if ground_truth else None
    plan = plan_batch(dirs, calib, out, pairs, closure or reconstruct)
    for w in dict.fromkeys(w for j in plan for w in j.calib.warnings):
        log.warning(w)
    with batch_lock(out):       # a second batch on OUT refuses (exit 2) until this one ends
        summaries = _run_pairs(ctx, plan, options, mode, jobs, threads, scheduler, quiet,
                               reconstruct, link)
        if gt is not None:
            summaries = add_ground_truth(summaries, gt)
        stats = summarize(summaries)
        trips = triplets(plan, summaries) if closure else []
        _add_stats(stats, dirs, plan, summaries, out, gt, trips if closure else None,
                   reconstruct, mapper, options.seed)
        meta = {"folders": [str(d) for d in dirs], "pairs": pairs, "closure": closure,
                "options": options.to_dict(), "ground_truth": ground_truth}
        paths = write_summary(out, summaries, stats, meta, triplets=trips, html=options.html)
    click.echo(format_summary(stats, paths))
    if (stats["failed"] or stats["degenerate"]
            or any(m["status"] == "failed" for m in stats.get("reconstruction", []))):
        ctx.exit(EXIT_SOME_FAILED)


def _checked_options(ctx: click.Context, resume: bool, overwrite: bool, jobs: int,
                     threads: int | None, scheduler: str | None, kw: dict):
    """The usage checks (UsageError), the warnings of option combinations, and the run's
    options.  -> (mode "resume" / "overwrite" / "new", RunOptions)."""
    from ..batch.execute import check_workers

    if resume and overwrite:
        raise click.UsageError("--resume and --overwrite exclude each other")
    mode = "resume" if resume else "overwrite" if overwrite else "new"
    if kw.pop("calib2"):
        raise click.UsageError("batch uses one calibration per folder (--calib or DIR/calib.yaml); "
                               "--calib2 is for `twoview run`")
    check_workers(jobs, threads, scheduler)
    for w in check_combinations(ctx):
        log.warning(w)
    options = build_run_options(kw)
    if scheduler and not log.isEnabledFor(logging.DEBUG):    # Dask logs its start-up at INFO
        os.environ.setdefault("DASK_DISTRIBUTED__LOGGING__DISTRIBUTED", "warning")
    return mode, options


def _progress(total: int, quiet: bool):
    """A progress bar on stderr (None when quiet) and the run's callback(summary, done, total)
    that logs each failed pair and counts the failures on the bar.  -> (bar, callback)."""
    failures = 0
    bar = None if quiet else click.progressbar(length=total, label="pairs", file=sys.stderr,
                                               show_eta=True, show_pos=True)

    def progress(summary, done, total):
        nonlocal failures
        failures += summary.status != "ok"
        if summary.status != "ok":
            log.warning("%s/%s__%s: %s: %s", summary.folder, summary.image1, summary.image2,
                        summary.status, summary.error)
        if bar is not None:
            bar.label = f"pairs ({failures} failed)"
            bar.update(1)
    return bar, progress


def _run_pairs(ctx: click.Context, plan: list, options, mode: str, jobs: int,
               threads: int | None, scheduler: str | None, quiet: bool, reconstruct: bool,
               link: bool) -> list:
    """Every pair of the plan (batch.run_batch), with --reconstruct each pair's matches
    written for the model, with --link in linked order (reconstruction.linking).  Ctrl-C
    exits 130 (completed pairs are kept).  -> the PairSummary list."""
    from ..batch import run_batch

    bar, progress = _progress(len(plan), quiet)
    try:
        if bar is not None:
            bar.__enter__()
        from ..reconstruction.matches import write_matches

        def run(js, pool=None):
            return run_batch(js, options, mode, jobs, scheduler, progress, threads,
                             extra_output=write_matches if reconstruct else None, pool=pool)
        if reconstruct and link:            # the waves share one pool of workers
            from ..parallel import worker_pool
            from ..reconstruction.linking import run_linked
            with worker_pool(jobs if scheduler is None else 1) as pool:
                return run_linked(plan, lambda js: run(js, pool))
        return run(plan)
    except KeyboardInterrupt:
        click.echo("\ntwoview: interrupted; completed pairs are kept: rerun with --resume",
                   err=True)
        ctx.exit(EXIT_INTERRUPTED)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)


def _add_stats(stats: dict, dirs: tuple[str, ...], plan: list, summaries: list, out: str, gt,
               trips: list | None, reconstruct: bool, mapper: str, seed: int) -> None:
    """stats["closure"] from the triplets (None: --closure not given), stats["reconstruction"]
    with --reconstruct: one model per folder (reconstruction.reconstruct_batch)."""
    if trips is not None:
        from ..batch.closure import closure_stats
        stats["closure"] = closure_stats(trips)
    if reconstruct:
        from ..reconstruction import ReconstructOptions, reconstruct_batch
        stats["reconstruction"] = [m.to_json() for m in reconstruct_batch(
            dirs, plan, summaries, out, ReconstructOptions(mapper=mapper, seed=seed), gt)]


def format_summary(stats: dict, paths: dict) -> str:
    """The text printed on stdout: counts, ground-truth errors, the files written."""
    lines = [f"{stats['pairs']} pairs: {stats['ok']} ok, {stats['degenerate']} degenerate, "
             f"{stats['failed']} failed ({stats['resumed']} from an earlier run)"]
    for key, g in stats.get("ground_truth", {}).items():
        w = g["within_std"]
        lines.append(f"{key:<11s} error median {g['median_error_deg']:.4f} deg, mean "
                     f"{g['mean_error_deg']:.4f} deg; within 1/2/3 estimated std: "
                     f"{w['1']}/{w['2']}/{w['3']} of {g['evaluated']}")
    c = stats.get("closure")
    if c is not None:
        lines.append(f"closure     {c['triplets']} triplets, {c['left_out']} left out"
                     + (f"; rotation within 2 sigma: {c['rotation_within_2sigma']}/{c['evaluated']} "
                        f"({c['rotation_within_2sigma_fraction']:.0%}), median closure / sigma "
                        f"{c['median_closure_over_sigma']:.2f}; coplanarity within 2 sigma: "
                        + (f"{c['coplanarity_within_2sigma_fraction']:.0%}"
                           if c['coplanarity_within_2sigma_fraction'] is not None else "n/a")
                        if c["evaluated"] else ""))
    lines += [model_line(m) for m in stats.get("reconstruction", [])]
    lines += [f"wrote {k:<5s} {p}" for k, p in paths.items()]
    return "\n".join(lines)


def model_line(m: dict) -> str:
    """The summary line of one folder's model (FolderModel.to_json())."""
    if m["status"] == "failed":
        return f"model       {m['folder']}: failed: {m['error']}"
    line = (f"model       {m['folder']}: {m['registered']}/{m['images']} images registered, "
            f"{m['points']} points, {m['pairs_used']} pairs ({len(m['pairs_left_out'])} left out), "
            f"reprojection {m['mean_reprojection_px']:.3f} px -> {m['out_dir']}")
    g = m.get("ground_truth")
    if g:
        line += (f"; vs ground truth: centres within {g['max_centre_error_percent']:.3f}% of the "
                 f"spread, median relative rotation {g['median_relative_rotation_deg']:.4f} deg")
    if m["status"] == "split":
        line += f"\nmodel       {m['folder']}: {m['error']}"
    if m["unregistered"]:
        line += f"\nmodel       {m['folder']}: not registered: {', '.join(m['unregistered'])}"
    if m.get("mapper_fallback"):
        line += f"\nmodel       {m['folder']}: {m['mapper_fallback']}"
    if m.get("contradicted_pairs"):
        from ..reconstruction.evaluate import CONTRADICTION_Z
        bad = ", ".join(c["pair"] for c in m["contradicted_pairs"])
        line += (f"\nmodel       {m['folder']}: warning: its poses contradict pair(s) {bad} by "
                 f"more than {CONTRADICTION_Z:.0f} of their std (model.json contradicted_pairs)")
    return line

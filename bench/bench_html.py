"""report.html of the bundled pair: its size, the time it takes to open in headless Chromium,
and the time writing it adds to a run.

Usage: python bench/bench_html.py [--repeat N] [--also FILE ...]
- size: the run's report.html for samples/fountain-P11 0004-0005 (target <= 5 MB);
- open: N fresh pages in one headless Chromium, medians (bench/html_open.py): from navigation
  start to the first paint, the load event (the page is there: text, tables, flow image; target
  < 2 s), the 3-D view started (after the first frame that follows the load event), three.js
  evaluated and the 3-D view drawn (its frame painted; target < 2 s); and the CPU time of the
  browser's renderer and gpu processes.  Beside the report, opened in turn with it: the same
  page without the 3-D view; with 20 000 points (MAX_VIEW_POINTS: the most a view draws); and
  any --also pages (e.g. a report.html written by an older twoview, for comparison);
- write: write_outputs (the run's whole set) with html on and off, alternating, N times each,
  on one PairResult; the difference is what the HTML adds (target <= 0.1 s);
- a 34-pair batch page: one pair's folder copied 34 times, its report.html built by
  batch_html and opened: every thumbnail decoded, its size and the time to the load event.
Prints the machine's load average: the timings are wall-clock on a shared machine.
"""

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def pair_result():
    from twoview_cli.calibration import read_calibration
    from twoview_cli.pipeline import run_pair
    s = ROOT / "samples" / "fountain-P11"
    return run_pair(s / "0004.jpg", s / "0005.jpg", read_calibration(ROOT / "calib" / "fountain-P11.yaml"))


def time_writes(result, repeat: int, tmp: Path) -> tuple[dict, dict]:
    """-> ({html: wall-clock s per write}, {html: CPU s of this process per write})."""
    from twoview_cli.outputs import write_outputs
    from twoview_cli.report import build_report
    times, cpu = {True: [], False: []}, {True: [], False: []}
    for i in range(repeat):
        for html in (False, True):
            r = dataclasses.replace(result, options=dataclasses.replace(result.options, html=html))
            report = build_report(r)
            t, c = time.perf_counter(), time.process_time()
            write_outputs(r, tmp / f"w{i}{html}", report)
            times[html].append(time.perf_counter() - t)
            cpu[html].append(time.process_time() - c)
    return times, cpu


def open_pages(page: Path, repeat: int, tmp: Path, also=()) -> tuple[dict, dict]:
    """-> (times, sizes) of the report and its variants (html_open.open_times)."""
    import json
    import numpy as np
    from html_open import open_times, variant
    from twoview_cli.report.html import run_html
    from twoview_cli.report.threejs import viewer_scripts
    from twoview_cli.report.scene3d import MAX_VIEW_POINTS
    pages = {"report.html": (page, True),
             "without the 3-D view": (variant(page, tmp / "no3d.html", None), False)}
    rep = json.loads((page.parent / "report.json").read_text())
    rng = np.random.default_rng(0)
    many = tmp / "points.html"
    many.write_text(run_html(rep, (page.parent / "flow.png").read_bytes(),
                             rng.normal(size=(MAX_VIEW_POINTS, 3)) + [0, 0, 4],
                             rng.integers(0, 256, (MAX_VIEW_POINTS, 3)), viewer_scripts()))
    pages[f"{MAX_VIEW_POINTS} points"] = (many, True)
    pages.update({f"--also {f.name}": (f, True) for f in map(Path, also)})
    return open_times(pages, repeat), {k: f.stat().st_size for k, (f, _) in pages.items()}


def batch_34(pair_dir: Path, tmp: Path) -> tuple[int, int, int, float]:
    """-> (thumbnails, of them decoded, page bytes, navigation start to load event s)."""
    import json
    import shutil
    from browser import open_page, start
    from twoview_cli.batch import summarize
    from twoview_cli.batch.plot import summary_png
    from twoview_cli.batch.record import PairSummary
    from twoview_cli.report.batch_html import batch_html
    report = json.loads((pair_dir / "report.json").read_text())
    summaries = []
    for i in range(34):
        d = tmp / "batch" / "seq" / f"{i:04d}__{i + 1:04d}"
        shutil.copytree(pair_dir, d)
        summaries.append(PairSummary.from_report(report, folder="seq", image1=f"{i:04d}.jpg",
                                                 image2=f"{i + 1:04d}.jpg", out_dir=str(d)))
    page = tmp / "batch" / "report.html"
    page.write_text(batch_html(tmp / "batch", [s.columns() for s in summaries], [],
                               summarize(summaries), {"folders": ["seq"], "pairs": "consecutive"},
                               {"summary.png": summary_png(summaries)}))
    pw, browser = start()
    try:
        got = open_page(browser, page, wait_scenes=False)
        n, ok, load = got.page.evaluate(
            "[document.querySelectorAll('#pairs img').length, [...document.querySelectorAll("
            "'#pairs img')].filter(i => i.complete && i.naturalWidth > 0).length, "
            "performance.getEntriesByType('navigation')[0].loadEventStart]")
    finally:
        browser.close()
        pw.stop()
    return n, ok, page.stat().st_size, load / 1e3


def main() -> None:
    from html_open import median, table
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--also", nargs="*", default=[], help="more pages to open, with 3-D views")
    args = ap.parse_args()
    n = args.repeat
    result = pair_result()
    print(f"load average {os.getloadavg()} on {os.cpu_count()} cores; {n} repeats, medians")
    with tempfile.TemporaryDirectory() as d:
        times, cpu_w = time_writes(result, n, Path(d))
        page = Path(d) / "w0True" / "report.html"
        opened, sizes = open_pages(page, n, Path(d), args.also)
        thumbs, decoded, bsize, bload = batch_34(Path(d) / "w0True", Path(d))
    med = {k: statistics.median(v) for k, v in times.items()}
    cmed = {k: statistics.median(v) for k, v in cpu_w.items()}
    t = opened["report.html"]
    print(f"load average {os.getloadavg()} after")
    print(table(opened, sizes) + "\n")
    print("| measure | value | target |\n|---|---|---|")
    print(f"| report.html size (bundled pair) | {sizes['report.html'] / 1e6:.2f} MB | <= 5 MB |")
    print(f"| open: navigation start -> load event | {median(t['load']) / 1e3:.2f} s "
          f"(max {max(t['load']) / 1e3:.2f}) | < 2 s |")
    print(f"| open: navigation start -> 3-D view drawn | {median(t['drawn']) / 1e3:.2f} s "
          f"(max {max(t['drawn']) / 1e3:.2f}) | < 2 s |")
    print(f"| write_outputs --no-html | {med[False] * 1e3:.0f} ms | |")
    print(f"| write_outputs with html | {med[True] * 1e3:.0f} ms | |")
    print(f"| added by the HTML | {(med[True] - med[False]) * 1e3:.0f} ms | <= 100 ms |")
    print(f"| added by the HTML, CPU time of the process | "
          f"{(cmed[True] - cmed[False]) * 1e3:.0f} ms | |")
    print(f"| added by the first HTML of a process (imports, bundle read) | "
          f"{(times[True][0] - med[False]) * 1e3:.0f} ms | <= 100 ms |")
    print(f"| 34-pair batch page: thumbnails decoded | {decoded} of {thumbs} | all |")
    print(f"| 34-pair batch page: size, to load event | {bsize / 1e6:.2f} MB, {bload:.2f} s | |")


if __name__ == "__main__":
    main()

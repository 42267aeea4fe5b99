"""report.html of the bundled pair: its size, the time it takes to open in headless Chromium,
and the time writing it adds to a run.

Usage: python bench/bench_html.py [--repeat N]
- size: the run's report.html for samples/fountain-P11 0004-0005 (target <= 5 MB);
- open: from the load event to the 3-D view drawn (the page's own performance marks), median of
  N fresh pages in one headless Chromium (target < 2 s); navigation start to drawn beside it;
- write: write_outputs (the run's whole set) with html on and off, alternating, N times each,
  on one PairResult; the difference is what the HTML adds (target <= 0.1 s).  With a cold
  cache of the compressed plotly.js (the first report after installing plotly) and a warm one;
  the import of plotly.graph_objects is timed too, for comparison (the report never does it).
- a 34-pair batch page: one pair's folder copied 34 times, its report.html built by
  batch_html and opened: every thumbnail decoded, its size and the time to the load event.
Prints the machine's load average: the timings are wall-clock on a shared machine.
"""

import argparse
import dataclasses
import os
import statistics
import subprocess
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


def cold_bundle_s() -> float:
    from twoview_cli.report import plotlyjs
    with tempfile.TemporaryDirectory() as d:
        os.environ["XDG_CACHE_HOME"] = d
        plotlyjs._cached.cache_clear()
        t = time.perf_counter()
        plotlyjs.plotly_bundle()
        dt = time.perf_counter() - t
    del os.environ["XDG_CACHE_HOME"]
    plotlyjs._cached.cache_clear()
    return dt


def import_plotly_s() -> float:
    code = ("import time; t = time.perf_counter(); import plotly.graph_objects; "
            "print(time.perf_counter() - t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout)


def _cpu_s() -> float:
    """CPU seconds (user + system) of this process's descendants: the Playwright driver and
    every Chromium process (load-independent, unlike the wall-clock times)."""
    import psutil
    total = 0.0
    for p in psutil.Process().children(recursive=True):
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total


def open_times(page_file: Path, repeat: int) -> tuple[list[float], list[float], list[float]]:
    from browser import open_page, start
    pw, browser = start()
    from_load, from_nav, cpu = [], [], []
    try:
        for _ in range(repeat):
            c0 = _cpu_s()
            got = open_page(browser, page_file, wait_scenes=True)
            cpu.append(_cpu_s() - c0)
            load, drawn = got.page.evaluate(
                "[performance.getEntriesByType('navigation')[0].loadEventStart, "
                "performance.getEntriesByName('twoview-rendered')[0].startTime]")
            from_load.append((drawn - load) / 1e3)
            from_nav.append(drawn / 1e3)
            assert not got.errors, got.errors
            got.page.close()
    finally:
        browser.close()
        pw.stop()
    return from_load, from_nav, cpu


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
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    n = ap.parse_args().repeat
    result = pair_result()
    cold = cold_bundle_s()
    with tempfile.TemporaryDirectory() as d:
        times, cpu_w = time_writes(result, n, Path(d))
        page = Path(d) / "w0True" / "report.html"
        size = page.stat().st_size
        load, nav, cpu = open_times(page, n)
        thumbs, decoded, bsize, bload = batch_34(Path(d) / "w0True", Path(d))
    med = {k: statistics.median(v) for k, v in times.items()}
    cmed = {k: statistics.median(v) for k, v in cpu_w.items()}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {n} repeats, medians")
    print("| measure | value | target |\n|---|---|---|")
    print(f"| report.html size (bundled pair) | {size / 1e6:.2f} MB | <= 5 MB |")
    print(f"| open: load event -> 3-D view drawn | {statistics.median(load):.2f} s "
          f"(min {min(load):.2f}) | < 2 s |")
    print(f"| open: navigation start -> 3-D view drawn | {statistics.median(nav):.2f} s "
          f"(min {min(nav):.2f}) | |")
    print(f"| open: CPU time of the browser's processes | {statistics.median(cpu):.2f} s | |")
    print(f"| write_outputs --no-html | {med[False] * 1e3:.0f} ms | |")
    print(f"| write_outputs with html (warm cache) | {med[True] * 1e3:.0f} ms | |")
    print(f"| added by the HTML (warm cache) | {(med[True] - med[False]) * 1e3:.0f} ms | <= 100 ms |")
    print(f"| added by the HTML, CPU time of the process (warm cache) | "
          f"{(cmed[True] - cmed[False]) * 1e3:.0f} ms | |")
    print(f"| added by the first HTML of a process (imports, cache read) | "
          f"{(times[True][0] - med[False]) * 1e3:.0f} ms | <= 100 ms |")
    print(f"| compressing plotly.js once (cold cache) | {cold * 1e3:.0f} ms | |")
    print(f"| import plotly.graph_objects (not done) | {import_plotly_s() * 1e3:.0f} ms | |")
    print(f"| 34-pair batch page: thumbnails decoded | {decoded} of {thumbs} | all |")
    print(f"| 34-pair batch page: size, to load event | {bsize / 1e6:.2f} MB, {bload:.2f} s | |")


if __name__ == "__main__":
    main()

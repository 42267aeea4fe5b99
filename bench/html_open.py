"""Opening a report.html in headless Chromium (tests/browser.py), timed: the page's own marks
and the CPU time of the browser's processes by kind.  Used by bench_html.py.

Marks, in ms from navigation start (median of the repeats):
- fcp: first contentful paint; load: the load event (the page's text, tables and images are in);
- start: the 3-D view starts, right after the first frame after the load event was painted
  (report/viewer.js); library: the 3-D library evaluated (three.js; plotly.js in a page written
  before, whose mark was twoview-plotly); drawn: every 3-D scene drawn, and the frame it was
  drawn in painted (viewer.js marks it at the next animation frame).
CPU seconds: the renderer's main thread (a Chromium trace: the thread that parses the page, runs
three.js and blocks clicks meanwhile); by process kind (psutil, this process's descendants, from
the page's creation to its last mark): the renderer (all its threads), the gpu-process (WebGL,
in software: the browser runs with --disable-gpu), all of Chromium's.  Every page is opened in a
fresh browser.
"""

import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

MARKS = ("fcp", "load", "start", "library", "drawn")
MARKS_JS = """(() => { const nav = performance.getEntriesByType('navigation')[0];
  const m = n => { const e = performance.getEntriesByName(n)[0]; return e ? e.startTime : null; };
  return {fcp: m('first-contentful-paint'), load: nav.loadEventStart, start: m('twoview-start'),
          library: m('twoview-library') ?? m('twoview-plotly'), drawn: m('twoview-rendered')};
  })()"""


def cpu_by_kind() -> dict:
    """CPU seconds (user + system) of this process's descendants, summed by Chromium's
    --type= (renderer, gpu-process, ...; 'browser' without one, 'driver' for Playwright's)."""
    import psutil
    out = {}
    for p in psutil.Process().children(recursive=True):
        try:
            cmd = " ".join(p.cmdline())
            t = p.cpu_times()
        except psutil.Error:
            continue
        m = re.search(r"--type=([\w-]+)", cmd)
        kind = m.group(1) if m else ("browser" if "chrom" in cmd else "driver")
        out[kind] = out.get(kind, 0.0) + t.user + t.system
    return out


def main_thread_cpu(trace: Path) -> float:
    """CPU seconds of the busiest renderer main thread in a Chromium trace ("toplevel" tasks'
    thread durations): what the page's own thread spent, whatever the machine's load."""
    import json
    ev = json.loads(trace.read_text())
    ev = ev["traceEvents"] if isinstance(ev, dict) else ev
    main = {(e["pid"], e["tid"]) for e in ev if e.get("ph") == "M"
            and e["name"] == "thread_name" and e["args"].get("name") == "CrRendererMain"}
    cpu = {}
    for e in ev:
        if e.get("ph") == "X" and "tdur" in e and (e["pid"], e["tid"]) in main:
            cpu[e["pid"]] = cpu.get(e["pid"], 0) + e["tdur"]
    return max(cpu.values(), default=0) / 1e6


def open_once(browser, page_file: Path, scenes: bool) -> dict:
    """One fresh page: its marks (ms) and the CPU s it cost by kind; fails on console errors."""
    import tempfile
    from browser import open_page
    with tempfile.TemporaryDirectory() as d:
        trace = Path(d) / "trace.json"
        browser.start_tracing(path=str(trace), categories=["toplevel"])
        c0 = cpu_by_kind()
        got = open_page(browser, page_file, wait_scenes=scenes)
        c1 = cpu_by_kind()
        browser.stop_tracing()
        row = got.page.evaluate(MARKS_JS)
        assert not got.errors, got.errors
        got.page.close()
        row["main"] = main_thread_cpu(trace)
    cpu = {k: c1[k] - c0.get(k, 0.0) for k in c1}
    row.update(renderer=cpu.get("renderer", 0.0), gpu=cpu.get("gpu-process", 0.0),
               cpu=sum(v for k, v in cpu.items() if k != "driver"))
    return row


def open_times(pages: dict, repeat: int) -> dict:
    """{name: (file, has scenes)} -> {name: {key: [values]}}: each page opened in a browser of
    its own (a second page in the same browser finds its shaders compiled), the pages in turn
    (interleaved, so that the machine's load falls on all of them alike)."""
    from browser import start
    rows = {name: [] for name in pages}
    for _ in range(repeat):
        for name, (file, scenes) in pages.items():
            pw, browser = start()
            try:
                rows[name].append(open_once(browser, file, scenes))
            finally:
                browser.close()
                pw.stop()
    return {n: {k: [r[k] for r in rs if r[k] is not None] for k in rs[0]} for n, rs in rows.items()}


def median(v: list) -> float | None:
    return statistics.median(v) if v else None


def table(times: dict, sizes: dict) -> str:
    """A markdown table: one row per page, the marks in s and the CPU s, medians."""
    head = ("| page | MB | first paint | load event | 3-D start | library run | 3-D drawn "
            "| CPU main thread | CPU renderer | CPU gpu | CPU all |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for name, t in times.items():
        cells = [f"{median(t[k]) / 1e3:.2f}" if median(t[k]) is not None else "\u2013"
                 for k in MARKS]
        cells += [f"{median(t[k]):.2f}" for k in ("main", "renderer", "gpu", "cpu")]
        lines.append(f"| {name} | {sizes[name] / 1e6:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def variant(page: Path, dest: Path, js: str | None) -> Path:
    """page with its inlined three.js replaced by js (None: the 3-D view, three.js and the
    viewer removed, the page otherwise the same)."""
    text = page.read_text()
    lib = re.compile(r'(<script type="text/plain" id="three-js"[^>]*>).*?(</script>)', re.S)
    if js is None:
        text = re.sub(r'<script type="text/plain" id="three-js".*?</script><script>.*?</script>',
                      "", text, count=1, flags=re.S)
        text = re.sub(r'<div class="scene"[^>]*></div>', "", text)
    else:
        text = lib.sub(lambda m: m.group(1) + js.replace("</script", "<\\/script") + m.group(2),
                       text, count=1)
    dest.write_text(text)
    return dest

"""Throughput of ``twoview batch`` on --copies sequences of the eleven fountain-P11 views (ten
consecutive pairs each: 40 pairs by default, so that the fixed cost of a batch, its imports and
summary, weighs as in a real batch of 30+ pairs) with --jobs 1 and --jobs 2, as a user runs it (a
fresh ``twoview`` process, imports included).

Usage: python bench/bench_batch.py [DATA_DIR] [--repeat K] [--copies C] [-- EXTRA BATCH ARGS]
(default ../shared/data/fountain-P11; the copies are folders of symbolic links)
Also times --jobs 1 --threads 1 (OpenCV on one thread), which separates the process-level
scaling from OpenCV's own threading (DIS flow uses both cores when it runs alone).
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TWOVIEW = Path(sys.executable).with_name("twoview")


def sequences(data: Path, copies: int, root: Path) -> list[Path]:
    """copies folders seq0, seq1, ... of symbolic links to data/images/*.jpg."""
    dirs = []
    for c in range(copies):
        d = root / f"seq{c}"
        d.mkdir()
        for f in sorted((data / "images").glob("*.jpg")):
            (d / f.name).symlink_to(f)
        dirs.append(d)
    return dirs


def run(data, dirs, jobs, extra):
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(TWOVIEW), "batch", *map(str, dirs), "--calib", str(ROOT / "calib" / "fountain-P11.yaml"),
               "--out", tmp, "-q", "--jobs", str(jobs), "--ground-truth", str(data / "cameras.json"), *extra]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            sys.exit(f"twoview batch failed ({p.returncode}): {p.stderr or p.stdout}")
        return wall, p.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=ROOT.parent / "shared" / "data" / "fountain-P11", type=Path)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--copies", type=int, default=4)
    ap.add_argument("extra", nargs="*", help="extra arguments for every batch")
    a = ap.parse_args()
    links = tempfile.TemporaryDirectory()
    dirs = sequences(a.data, a.copies, Path(links.name))
    n_pairs = 10 * a.copies
    print(f"{n_pairs} pairs\n{'configuration':<40} | {'wall s (best)':>13} | {'pairs/s':>7}")
    best = {}
    configs = [("--jobs 1 (OpenCV default threads)", 1, a.extra),
               ("--jobs 2 (one OpenCV thread each)", 2, a.extra),
               ("--jobs 1 --threads 1", 1, ["--threads", "1", *a.extra])]
    out = ""
    for name, jobs, extra in configs:
        walls = []
        for _ in range(a.repeat):
            w, out_ = run(a.data, dirs, jobs, extra)
            walls.append(w)
            out = out or out_
        best[name] = min(walls)
        print(f"{name:<40} | {best[name]:13.2f} | {n_pairs / best[name]:7.2f}")
    j1, j2, j1s = (best[c[0]] for c in configs)
    print(f"scaling --jobs 1 -> 2: {j1 / j2:.2f}x (against single-threaded --jobs 1: {j1s / j2:.2f}x)")
    print(out)
    links.cleanup()


if __name__ == "__main__":
    main()

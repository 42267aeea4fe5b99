"""Wall time of ``twoview simulate all`` at the papers' trial counts, jobs 1 and 2.

Usage: python bench/bench_simulate.py [--jobs 1,2] [--keep DIR]
Runs the CLI in a subprocess (imports included, as a user sees it) and prints a table; the
outputs go to a temporary folder, or DIR/jobs<N> with --keep.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", default="1,2")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", default=None)
    a = ap.parse_args()
    twoview = Path(sys.executable).with_name("twoview")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(a.keep) if a.keep else Path(tmp)
        for j in [int(v) for v in a.jobs.split(",")]:
            out = base / f"jobs{j}"
            t = time.perf_counter()
            subprocess.run([str(twoview), "simulate", "all", "-j", str(j), "-q", "--seed", str(a.seed),
                            "--out", str(out)], check=True, stdout=subprocess.DEVNULL,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
            rows.append((j, time.perf_counter() - t, out))
        same = len(rows) < 2 or all((rows[0][2] / f.name).read_bytes() == f.read_bytes()
                                    for r in rows[1:] for f in sorted(r[2].glob("*.csv")))
        print(f"twoview simulate all (paper trial counts), {os.cpu_count()} CPUs\n")
        print("| jobs | wall s |")
        print("|---|---|")
        for j, s, _ in rows:
            print(f"| {j} | {s:.1f} |")
        print(f"\nCSV identical across jobs: {same}")


if __name__ == "__main__":
    main()

"""Triplet closure on fountain-P11 over every triplet within reach (issue 18's closure target).

Runs ``twoview batch IMAGES --pairs window=K --closure`` (every pair up to K views apart; every
triplet a < b < c with c - a <= K closed) unless --from names a finished run, then counts the
triplets' rotation closures within 2 sigma_c, the chi^2(3) 95 % test and the coplanarity test,
by the triplet's span c - a and over all.  Closure needs no ground truth.

    python bench/bench_closure.py [--window 5] [--jobs 2] [--from OUT]
"""

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fountain-P11"
TWOVIEW = Path(sys.executable).with_name("twoview")


def triplet_rows(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "triplet"]


def span(r: dict) -> int:
    return int(Path(r["image3"]).stem) - int(Path(r["image1"]).stem)


def table(rows: list[dict]) -> str:
    lines = ["| span c - a | triplets | rotation within 2σ_c | χ²(3) 95 % | median closure / σ_c "
             "| coplanarity within 2σ |", "|---|---|---|---|---|---|"]
    groups = sorted({span(r) for r in rows})
    for g in [*groups, None]:
        sel = [r for r in rows if g is None or span(r) == g]
        ratio = np.array([float(r["closure_angle_deg"]) / float(r["closure_std_deg"]) for r in sel])
        p = np.array([float(r["closure_p_value"]) for r in sel])
        z = np.array([abs(float(r["coplanarity_z"])) for r in sel if r["coplanarity_z"]])
        lines.append(f"| {'all' if g is None else g} | {len(sel)} | {np.sum(ratio <= 2)}/{len(sel)} "
                     f"({np.mean(ratio <= 2):.0%}) | {np.mean(p >= 0.05):.0%} | {np.median(ratio):.2f} "
                     f"| {np.mean(z <= 2):.0%} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--from", dest="out", type=Path, help="a finished batch --closure run")
    a = ap.parse_args()
    if a.out is None:
        a.out = Path(tempfile.mkdtemp(prefix="closure-"))
        t0 = time.perf_counter()
        subprocess.run([str(TWOVIEW), "batch", str(DATA / "images"), "--calib",
                        str(ROOT / "calib" / "fountain-P11.yaml"), "-o", str(a.out), "-q",
                        "--pairs", f"window={a.window}", "--closure", "--jobs", str(a.jobs),
                        "--no-crosscheck"], check=True)
        print(f"batch: {time.perf_counter() - t0:.1f} s, {a.out}")
    print(table(triplet_rows(a.out)))


if __name__ == "__main__":
    main()

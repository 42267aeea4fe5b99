"""Whole-process wall time of ``twoview run`` on the bundled pair against the OpenCV peer
(SIFT + ratio test + findEssentialMat USAC_MAGSAC + recoverPose, bench/opencv_peer.py), measured
side by side in one run (interleaved, best and median of --repeat), and the import times of the
heavy libraries (each in a fresh process, minus a bare interpreter).

Usage: python bench/bench_startup.py [--repeat K] [-- EXTRA TWOVIEW RUN ARGS]

Rows:
  peer                         bench/opencv_peer.py
  twoview run                  the installed command, default options (cross-check on)
  twoview run --no-crosscheck  without pycolmap
  ... + import open3d          the cost the run paid before the PLY was written with numpy
  twoview --help, run --help   the start alone; then which heavy libraries each command imports
Targets (issue 22): twoview run <= 0.6 x peer, --no-crosscheck <= 0.45 x peer.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
TWOVIEW = str(Path(PY).with_name("twoview"))
PAIR = [str(ROOT / "samples" / "fountain-P11" / f) for f in ("0004.jpg", "0005.jpg")]
CALIB = str(ROOT / "calib" / "fountain-P11.yaml")
DRIVER = "import sys; {pre}; from twoview_cli.cli.main import cli; sys.argv[0] = 'twoview'; cli()"


def wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr[-2000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("extra", nargs="*", help="extra arguments for every twoview run")
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="twoview-bench-startup-")
    run = ["run", *PAIR, "--calib", CALIB, "--out", out, *a.extra]
    rows = {
        "peer: OpenCV SIFT + MAGSAC + recoverPose": [PY, str(ROOT / "bench" / "opencv_peer.py"), *PAIR, CALIB],
        "twoview run": [TWOVIEW, *run],
        "twoview run --no-crosscheck": [TWOVIEW, *run, "--no-crosscheck"],
        "twoview run + import open3d (as before)": [PY, "-c", DRIVER.format(pre="import open3d"), *run],
    }
    times = {k: [] for k in rows}
    wall(rows["twoview run"])                      # warm the file cache
    for _ in range(a.repeat):
        for k, cmd in rows.items():
            times[k].append(wall(cmd))
    peer = statistics.median(times["peer: OpenCV SIFT + MAGSAC + recoverPose"])
    print(f"{'whole process':<42} | {'best s':>6} | {'median s':>8} | {'x peer':>6}")
    for k, t in times.items():
        print(f"{k:<42} | {min(t):6.3f} | {statistics.median(t):8.3f} | "
              f"{statistics.median(t) / peer:6.2f}")
    helps = {"twoview --help": [TWOVIEW, "--help"], "twoview run --help": [TWOVIEW, "run", "--help"]}
    print()
    for k, cmd in helps.items():
        t = [wall(cmd) for _ in range(a.repeat)]
        print(f"{k:<42} | {min(t):6.3f} | {statistics.median(t):8.3f} |")
    heavy = ("numpy", "cv2", "scipy", "matplotlib", "pycolmap", "open3d", "PIL")
    print(f"\n{'heavy libraries imported by':<42} | {', '.join(heavy)}")
    for k, cmd in {**helps, "twoview run --no-crosscheck": rows["twoview run --no-crosscheck"],
                   "twoview run": rows["twoview run"]}.items():
        p = subprocess.run([PY, "-X", "importtime", *cmd], capture_output=True, text=True)
        seen = {ln.rsplit("|", 1)[-1].strip() for ln in p.stderr.splitlines() if "|" in ln}
        print(f"{k:<42} | {', '.join(m for m in heavy if m in seen) or '-'}")
    bare = statistics.median(wall([PY, "-c", "pass"]) for _ in range(a.repeat))
    print(f"\n{'import (fresh process, minus bare python)':<42} | {'median s':>8}")
    for mod in ("numpy", "cv2", "pycolmap", "open3d", "twoview_cli.pipeline"):
        t = statistics.median(wall([PY, "-c", f"import {mod}"]) for _ in range(a.repeat))
        print(f"{mod:<42} | {t - bare:8.3f}")


if __name__ == "__main__":
    main()

"""Error bars on photographs larger than the flow (--max-side): fountain-P11's eleven views
upsampled to --width (INTER_CUBIC, JPEG 95, the calibration scaled to match), then
``twoview batch --pairs window=K --closure --ground-truth`` over them: triplet closure (no
ground truth needed) and the errors against the ground truth, as on the views themselves.
An upsampled view holds no more detail than the original, so its results should be the
original's: pass --native to run the same on the 1536 px views for comparison, and extra
batch arguments after ``--`` (e.g. ``-- --fb-threshold 3.90625`` for thresholds of one
full-size pixel at 6000 px, the behaviour before they were pixels of the flow).

    python bench/bench_large_photos.py [--width 6000] [--window 3] [--jobs 2] [--native] [-- ARGS]
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_closure import table, triplet_rows  # noqa: E402

from twoview_cli.calibration import read_calibration, write_calibration  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fountain-P11"
TWOVIEW = Path(sys.executable).with_name("twoview")


def upsampled(folder: Path, width: int) -> Path:
    """folder/ with the views at width x (width * 2/3) and calib.yaml."""
    folder.mkdir(parents=True, exist_ok=True)
    for f in sorted((DATA / "images").glob("*.jpg")):
        im = cv2.imread(str(f))
        size = (width, round(width * im.shape[0] / im.shape[1]))
        cv2.imwrite(str(folder / f.name), cv2.resize(im, size, interpolation=cv2.INTER_CUBIC),
                    [cv2.IMWRITE_JPEG_QUALITY, 95])
    cal = read_calibration(ROOT / "calib" / "fountain-P11.yaml")
    write_calibration(folder / "calib.yaml", cal.scaled_to(*size))
    return folder


def batch(images: Path, calib: Path, out: Path, window: int, jobs: int, extra: list[str]) -> str:
    cmd = [str(TWOVIEW), "batch", str(images), "--calib", str(calib), "--out", str(out), "-q",
           "--pairs", f"window={window}", "--closure", "--jobs", str(jobs),
           "--ground-truth", str(DATA / "cameras.json"), *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"twoview batch failed ({p.returncode}): {p.stderr or p.stdout}")
    return f"{p.stdout.splitlines()[0]} ({time.perf_counter() - t0:.1f} s)\n" + "\n".join(
        line for line in p.stdout.splitlines() if line.startswith(("rotation", "translation")))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--width", type=int, default=6000)
    ap.add_argument("--window", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--native", action="store_true", help="also the 1536 px views themselves")
    ap.add_argument("extra", nargs="*", help="extra arguments for the batch")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = [(f"upsampled to {a.width} px", upsampled(Path(tmp) / "big", a.width), None)]
        if a.native:
            runs.append(("the views (1536 px)", DATA / "images", ROOT / "calib" / "fountain-P11.yaml"))
        for label, images, calib in runs:
            out = Path(tmp) / f"out-{images.name}"
            print(f"## {label}, batch {' '.join(a.extra)}".rstrip())
            print(batch(images, calib or images / "calib.yaml", out, a.window, a.jobs, a.extra))
            print(table(triplet_rows(out)) + "\n")


if __name__ == "__main__":
    main()

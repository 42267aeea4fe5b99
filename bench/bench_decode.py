"""Decoding at the size the flow uses (issue 22, item 3): JPEG draft decoding against full
decoding on 6000 x 4000 photographs, for speed and for accuracy.

The 6000 x 4000 JPEGs are fountain-P11 views UPSAMPLED (cv2.resize INTER_CUBIC from 1536 x
1024, saved at quality 95): the texture is the 1536 px one, so the accuracy compares the two
decodings, not the value of a real 24 MP photograph.

Usage: python bench/bench_decode.py [DATA_DIR] [--pairs N] [--repeat K]
Prints: the decoding times of one image (full RGB / draft RGB / draft luma, each then reduced to
the flow size), run_pair's rotation and translation errors against ground truth with full and
with draft decoding on N consecutive pairs, and the whole process ``twoview run
--no-crosscheck`` on one 6000 x 4000 pair (median of K).
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import cv2
import numpy as np

from twoview_cli import flow_resolution
from twoview_cli.calibration import Calibration, load_image
from twoview_cli.calibration.images import load_image_reduced, reduce_to
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions

from timing import best_s

ROOT = Path(__file__).resolve().parents[1]
SIZE = (6000, 4000)
FLOW = (1536, 1024)


def upsampled(src: Path, dst: Path) -> Path:
    if not dst.exists():
        big = cv2.resize(cv2.imread(str(src)), SIZE, interpolation=cv2.INTER_CUBIC)
        cv2.imwrite(str(dst), big, [cv2.IMWRITE_JPEG_QUALITY, 95])
    return dst


def full_decoding(path, size, colour=True, max_pixels=None, colour_side=0):
    """load_image_reduced's contract with the whole file decoded (the previous path)."""
    grey, rgb = load_image(path)
    return reduce_to(grey, size), (rgb if colour else None), grey.shape[::-1]



def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=ROOT.parent / "shared" / "data" / "fountain-P11", type=Path)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    gt = load_ground_truth(a.data / "cameras.json")
    names = sorted(gt)[: a.pairs + 1]
    tmp = Path(tempfile.mkdtemp(prefix="twoview-bench-decode-"))
    big = {n: upsampled(a.data / "images" / n, tmp / n) for n in names}
    p = big[names[0]]
    print(f"one {SIZE[0]}x{SIZE[1]} JPEG (upsampled), best of {a.repeat}, reduced to {FLOW[0]}x{FLOW[1]}:")
    for label, f in (("full decoding (RGB) + reduction", lambda: full_decoding(p, FLOW)),
                     ("draft RGB (1/2) + reduction", lambda: load_image_reduced(p, FLOW, True)),
                     ("draft luma (1/2) + reduction", lambda: load_image_reduced(p, FLOW, False))):
        print(f"  {label:<34} {best_s(f, a.repeat):6.3f} s")
    g_full = full_decoding(p, FLOW)[0].astype(int)
    g_draft = load_image_reduced(p, FLOW, False)[0].astype(int)
    print(f"  flow-size grey, draft luma - full: mean {np.mean(g_draft - g_full):+.3f}, "
          f"mean |d| {np.mean(np.abs(g_draft - g_full)):.3f}, max |d| {np.abs(g_draft - g_full).max()}")

    K = gt[names[0]][0]
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    opts = RunOptions(crosscheck=False)
    errs = {"full": [], "draft": []}
    for x, y in zip(names[:-1], names[1:]):
        R, T = relative_motion(gt, x, y)
        for label in errs:
            if label == "full":
                with mock.patch.object(flow_resolution, "load_image_reduced", full_decoding):
                    r = run_pair(big[x], big[y], cal, options=opts)
            else:
                r = run_pair(big[x], big[y], cal, options=opts)
            errs[label].append((rotation_error_deg(r.motion.R, R), translation_error_deg(r.motion.T, T),
                                r.timing_s["load"]))
        f, d = errs["full"][-1], errs["draft"][-1]
        print(f"  {x[:4]}-{y[:4]}: rotation {f[0]:.4f} / {d[0]:.4f} deg, translation {f[1]:.4f} / "
              f"{d[1]:.4f} deg (full / draft); load {f[2]:.2f} / {d[2]:.2f} s")
    for label, e in errs.items():
        e = np.array(e)
        print(f"{label:>6} decoding: median rotation {np.median(e[:, 0]):.4f} deg, translation "
              f"{np.median(e[:, 1]):.4f} deg, max {e[:, 0].max():.4f} / {e[:, 1].max():.4f}, load "
              f"{np.median(e[:, 2]):.2f} s")

    twoview = str(Path(sys.executable).with_name("twoview"))
    cmd = [twoview, "run", str(big[names[0]]), str(big[names[1]]), "--calib",
           str(ROOT / "calib" / "fountain-P11.yaml"), "--out", str(tmp / "out"), "--no-crosscheck"]
    subprocess.run(cmd, capture_output=True, check=True)
    walls = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        walls.append(time.perf_counter() - t0)
    print(f"whole process twoview run --no-crosscheck, {SIZE[0]}x{SIZE[1]} pair: median "
          f"{statistics.median(walls):.2f} s, best {min(walls):.2f} s")


if __name__ == "__main__":
    main()

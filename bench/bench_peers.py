"""fountain-P11 pairs 1..K views apart: twoview (run_pair, several correspondence settings)
next to PoseLib on SIFT matches, against ground truth.

Usage: python bench/bench_peers.py [MAX_SPACING] [DATA_DIR] [CONFIGS]   (default 5,
../shared/data/fountain-P11, all; CONFIGS: comma-separated indices into CONFIGS, e.g. 2,4)
Needs the bench extra (pip install -e .[bench]: poselib).  Prints per-spacing medians, the worst
pair, failures, and the mean time per correspondence sub-stage.  One run, not a test.
"""

import sys
import time
from pathlib import Path

import cv2
import numpy as np

import twoview_cli.pipeline as pipemod
from twoview_cli.calibration import Calibration
from twoview_cli.errors import TwoviewError
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions

#: RunOptions fields of each configuration (crosscheck off).
CONFIGS = {
    "today (no guidance, cell centres, dense FB)": dict(guidance="none", sampling="grid",
                                                        fb_check="dense"),
    "guided, cell centres, LK FB": dict(guidance="homography", sampling="grid"),
    "guided, textured, LK FB (default)": dict(),
    "default, 60 x 45 grid": dict(grid=(60, 45)),
    "default, Cauchy loss (RunOptions loss=cauchy)": dict(loss="cauchy"),
}


def poselib_pose(p1, p2, K):
    """PoseLib on full-resolution SIFT matches (ratio 0.8): (R, t) of x2 = R x1 + t, seconds."""
    import poselib
    t0 = time.perf_counter()
    sift = cv2.SIFT_create()
    k1, d1 = sift.detectAndCompute(cv2.imread(str(p1), 0), None)
    k2, d2 = sift.detectAndCompute(cv2.imread(str(p2), 0), None)
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(d1, d2, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < 0.8 * m[1].distance]
    a = np.float64([k1[m.queryIdx].pt for m in good])
    b = np.float64([k2[m.trainIdx].pt for m in good])
    cam = {"model": "PINHOLE", "width": 1536, "height": 1024,
           "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
    pose, _ = poselib.estimate_relative_pose(a, b, cam, cam, {"max_epipolar_error": 1.0}, {})
    return pose.R, pose.t, time.perf_counter() - t0


def main(max_spacing=5, data=Path(__file__).resolve().parents[1].parent / "shared/data/fountain-P11",
         configs=None):
    data, max_spacing = Path(data), int(max_spacing)
    chosen = list(CONFIGS) if configs is None else [list(CONFIGS)[int(i)] for i in configs.split(",")]
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    K = gt[names[0]][0]
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    pairs = [(names[i], names[i + k], k) for k in range(1, max_spacing + 1)
             for i in range(len(names) - k)]
    orig = pipemod.pair_correspondences     # the name run_pair calls: spied for the timings
    results = {}
    last = {}

    def spy(*a, **kw):
        c = orig(*a, **kw)
        last["c"] = c
        return c

    pipemod.pair_correspondences = spy
    for label in chosen:
        opts = RunOptions(crosscheck=False, **CONFIGS[label])
        run_pair(data / "images" / names[0], data / "images" / names[1], cal,
                 options=opts)                                         # warm-up
        rows = []
        for a, b, k in pairs:
            R, T = relative_motion(gt, a, b)
            try:
                r = run_pair(data / "images" / a, data / "images" / b, cal, options=opts)
                st = dict(last["c"].timing_s)
                st.update({k2: v for k2, v in r.timing_s.items() if k2 != "flow"})
                rows.append((k, rotation_error_deg(r.motion.R, R),
                             translation_error_deg(r.motion.T, T), st))
            except TwoviewError:
                rows.append((k, np.nan, np.nan, {}))
        results[label] = rows
    pipemod.pair_correspondences = orig
    rows = []
    for a, b, k in pairs:
        R, T = relative_motion(gt, a, b)
        Rp, tp, sec = poselib_pose(data / "images" / a, data / "images" / b, K)
        rows.append((k, rotation_error_deg(Rp, R), translation_error_deg(tp, T), {"total": sec}))
    results["PoseLib (full-res SIFT, ratio 0.8, 1 px)"] = rows

    print("| method | spacing | pairs | posed | median rot ° | median transl ° | max rot ° | max transl ° |")
    print("|---|---|---|---|---|---|---|---|")
    for label, rows in results.items():
        for k in range(1, max_spacing + 1):
            e = np.array([(r[1], r[2]) for r in rows if r[0] == k])
            ok = np.isfinite(e[:, 0])
            print(f"| {label} | {k} | {len(e)} | {ok.sum()} | {np.median(e[ok, 0]):.3f} | "
                  f"{np.median(e[ok, 1]):.3f} | {e[ok, 0].max():.3f} | {e[ok, 1].max():.3f} |")
    print()
    print("mean seconds per stage (all pairs):")
    for label, rows in results.items():
        keys = sorted({k for r in rows for k in r[3]})
        means = {k: np.mean([r[3][k] for r in rows if k in r[3]]) for k in keys}
        print(f"  {label}: " + ", ".join(f"{k} {v:.3f}" for k, v in means.items())
              + f"; sum {sum(means.values()):.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:])

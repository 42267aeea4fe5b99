"""Accuracy, honesty of the error estimates, and speed of ``run_pair`` on the ten consecutive
fountain-P11 pairs (1536 x 1024), next to pycolmap on the same correspondences.

Usage: python bench/bench_fountain.py [DATA_DIR]   (default ../shared/data/fountain-P11)
Prints one row per pair and a summary; timings exclude the cross-check (timed separately).
The default run refines the linear solution (Sampson, LM); the "linear" columns are the paper's
Section II solution of the same run with its Section III estimated std.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from twoview_cli.calibration import Calibration
from twoview_cli.crosscheck import Matches
from twoview_cli.crosscheck.colmap_pose import colmap_relative_pose
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.outputs import write_outputs
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions
from twoview_cli.report import build_report


#: The ground truth's own error per pair (rotation, translation direction), degrees, as
#: measured by bench/bench_gt_floor.py (2026-12-16 16:40, 19 pairs at spacings 1-2: the mean
#: dot product of two independent estimators' errors): point estimate, and the bootstrap 84th
#: percentile.
GT_FLOOR_DEG = (0.025, 0.065)
GT_FLOOR_HIGH_DEG = (0.030, 0.080)


def main(data=Path(__file__).resolve().parents[1].parent / "shared/data/fountain-P11"):
    data = Path(data)
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    K = gt[names[0]][0]
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    run_pair(data / "images" / names[0], data / "images" / names[1], cal,
             options=RunOptions(crosscheck=False))      # warm-up: imports
    rows = []
    print(f"{'pair':>11} | {'rot err':>8} | {'rot std':>8} | {'tr err':>7} | {'tr std':>7} | "
          f"{'lin rot':>7} | {'lin rstd':>8} | {'lin tr':>7} | {'lin tstd':>8} | "
          f"{'colmap rot':>10} | {'colmap tr':>9} | {'s/pair':>6} | {'xcheck s':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for a, b in zip(names[:-1], names[1:]):
            t0 = time.perf_counter()
            r = run_pair(data / "images" / a, data / "images" / b, cal, options=RunOptions())
            write_outputs(r, Path(tmp) / f"{a}_{b}", build_report(r))
            total = time.perf_counter() - t0 - r.timing_s.get("crosscheck", 0.0)
            R, T = relative_motion(gt, a, b)
            er, et = rotation_error_deg(r.motion.R, R), translation_error_deg(r.motion.T, T)
            # pycolmap on the same used samples, against ground truth
            idx = r.used
            same = Matches(r.x1_px[idx], r.x2_px[idx], "flow", 1536, 0)
            c = colmap_relative_pose(same, r.calib1, r.calib2, 1.0)
            Rc, tc = c.R, c.T
            cr, ct = rotation_error_deg(Rc, R), translation_error_deg(tc, T)
            lin, lc = r.linear, r.linear_errors
            rows.append((er, r.errors.rotation_std_deg, et, r.errors.translation_direction_std_deg, cr, ct,
                         total, r.timing_s.get("crosscheck", np.nan),
                         rotation_error_deg(lin.R, R), lc.rotation_std_deg,
                         translation_error_deg(lin.T, T), lc.translation_direction_std_deg))
            x = rows[-1]
            print(f"{a[:4]}-{b[:4]} | {er:8.4f} | {x[1]:8.4f} | {et:7.4f} | {x[3]:7.4f} | "
                  f"{x[8]:7.4f} | {x[9]:8.4f} | {x[10]:7.4f} | {x[11]:8.4f} | "
                  f"{cr:10.4f} | {ct:9.4f} | {total:6.3f} | {x[7]:8.3f}")
    a = np.array(rows)
    print(f"median rotation error {np.median(a[:, 0]):.4f} deg, translation {np.median(a[:, 2]):.4f} deg "
          f"(linear: {np.median(a[:, 8]):.4f} / {np.median(a[:, 10]):.4f}; "
          f"pycolmap on the same samples: {np.median(a[:, 4]):.4f} / {np.median(a[:, 5]):.4f})")
    for k in (1, 2, 3):
        print(f"actual within {k} estimated std: rotation {np.sum(a[:, 0] <= k * a[:, 1])}/10, "
              f"translation {np.sum(a[:, 2] <= k * a[:, 3])}/10; linear with its Sec. III std: "
              f"{np.sum(a[:, 8] <= k * a[:, 9])}/10, {np.sum(a[:, 10] <= k * a[:, 11])}/10")
    # The raw counts come first (above); then with the ground truth's own error, measured by
    # bench/bench_gt_floor.py, added in quadrature (point estimate and its 84th percentile).
    for floor in (GT_FLOOR_DEG, GT_FLOOR_HIGH_DEG):
        fr, ft = np.hypot(a[:, 1], floor[0]), np.hypot(a[:, 3], floor[1])
        print(f"with the ground truth's own error ({floor[0]} / {floor[1]} deg, bench_gt_floor.py) "
              f"in quadrature, within 2 std: rotation {np.sum(a[:, 0] <= 2 * fr)}/10, "
              f"translation {np.sum(a[:, 2] <= 2 * ft)}/10")
    print(f"mean s/pair (flow, rejection, algorithm, covariance, outputs): {a[:, 6].mean():.3f}; "
          f"cross-check {np.nanmean(a[:, 7]):.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:])

"""The ground truth's own error on fountain-P11, measured (issue 18, item 9: bench_fountain's
GT_FLOOR_DEG had no script).

Two estimators with independent correspondences: twoview (``run_pair``, dense DIS flow) and
SIFT 8k + Lowe's ratio 0.8 + pycolmap LO-RANSAC + refinement.  Against the ground truth each
error vector is ``e = a + g`` (the estimator's own error a or b, and the ground truth's g,
common to both); with a, b, g independent, ``E[e_A . e_B] = E[|g|^2]``.  So the mean over pairs
of e_A . e_B estimates the ground truth's mean squared error per pair, without trusting
either estimator's error bars.  Rotation: e = log(R_est R_gt^T) (3,); translation direction:
the unit T_est - T_gt in T_gt's tangent plane (2-D).  Degrees; the floor is
sqrt(max(mean e_A . e_B, 0)), with a bootstrap over pairs (1000 draws) for its 68 % interval.

Usage: python bench/bench_gt_floor.py [DATA_DIR] [--spacings 1,2]
"""

import argparse
from pathlib import Path

import cv2
import numpy as np

from twoview_cli.calibration import Calibration
from twoview_cli.crosscheck import Matches
from twoview_cli.crosscheck.colmap_pose import colmap_relative_pose
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.motion.linalg import rotation_log
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions


def sift_pose(p1, p2, cal):
    """SIFT 8k + ratio 0.8 + pycolmap (the cross-check's COLMAP pose: LO-RANSAC, trimmed
    inliers, refinement) on the (already undistorted) images: (R, T) or None."""
    sift = cv2.SIFT_create(nfeatures=8000)
    g1, g2 = (cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in (p1, p2))
    k1, d1 = sift.detectAndCompute(g1, None)
    k2, d2 = sift.detectAndCompute(g2, None)
    matches = cv2.BFMatcher(cv2.NORM_L2).knnMatch(d1, d2, k=2)
    good = [m for m, n in (p for p in matches if len(p) == 2) if m.distance < 0.8 * n.distance]
    a = np.float64([k1[m.queryIdx].pt for m in good])
    b = np.float64([k2[m.trainIdx].pt for m in good])
    out = colmap_relative_pose(Matches(a, b, "sift", max(g1.shape), 8000), cal, cal, 1.0)
    return None if out is None else (out.R, out.T)


def error_vectors(R, T, R_gt, T_gt):
    """(rotation error (3,), translation-direction error (3,), in T_gt's tangent plane), deg."""
    t, tg = T / np.linalg.norm(T), T_gt / np.linalg.norm(T_gt)
    t = t if t @ tg >= 0 else -t
    d = t - tg
    return np.degrees(rotation_log(R @ R_gt.T)), np.degrees(d - (d @ tg) * tg)


def floor(eA, eB, rng):
    """sqrt(mean e_A . e_B) and its bootstrap 16-84 % interval over pairs."""
    dots = np.einsum("ij,ij->i", eA, eB)
    boot = [np.mean(dots[rng.integers(0, len(dots), len(dots))]) for _ in range(1000)]
    f = lambda v: float(np.sqrt(max(v, 0.0)))
    return f(np.mean(dots)), f(np.percentile(boot, 16)), f(np.percentile(boot, 84))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=str(Path(__file__).resolve().parents[1].parent
                                                     / "shared/data/fountain-P11"))
    ap.add_argument("--spacings", default="1,2")
    a = ap.parse_args()
    data = Path(a.data)
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    K = gt[names[0]][0]
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    rows = []
    print(f"{'pair':>9} | {'A rot':>6} | {'B rot':>6} | {'A.B rot':>8} | {'A tr':>6} | {'B tr':>6} | "
          f"{'A.B tr':>8}")
    for s in (int(v) for v in a.spacings.split(",")):
        for n1, n2 in zip(names[:-s], names[s:]):
            R_gt, T_gt = relative_motion(gt, n1, n2)
            r = run_pair(data / "images" / n1, data / "images" / n2, cal,
                         options=RunOptions(crosscheck=False))
            b = sift_pose(data / "images" / n1, data / "images" / n2, cal)
            if b is None:
                print(f"{n1[:4]}-{n2[:4]} | SIFT + pycolmap found no pose")
                continue
            (ra, ta), (rb, tb) = (error_vectors(r.motion.R, r.motion.T, R_gt, T_gt),
                                  error_vectors(*b, R_gt, T_gt))
            rows.append((ra, rb, ta, tb))
            print(f"{n1[:4]}-{n2[:4]} | {np.linalg.norm(ra):6.3f} | {np.linalg.norm(rb):6.3f} | "
                  f"{ra @ rb:8.5f} | {np.linalg.norm(ta):6.3f} | {np.linalg.norm(tb):6.3f} | "
                  f"{ta @ tb:8.5f}", flush=True)
    rng = np.random.default_rng(0)
    ra, rb, ta, tb = (np.array([row[k] for row in rows]) for k in range(4))
    for name, eA, eB in (("rotation", ra, rb), ("translation direction", ta, tb)):
        f, lo, hi = floor(eA, eB, rng)
        print(f"{name}: ground-truth error per pair (RMS angle) {f:.4f} deg "
              f"(bootstrap 68 %: {lo:.4f}-{hi:.4f}); RMS error twoview "
              f"{np.sqrt(np.mean(np.sum(eA ** 2, 1))):.4f}, SIFT + pycolmap "
              f"{np.sqrt(np.mean(np.sum(eB ** 2, 1))):.4f}; {len(eA)} pairs")


if __name__ == "__main__":
    main()

"""The configuration verdict, the planar solver's speed and its two-fold ambiguity on synthetic
scenes (tests/planar_scenes.py: f = 1000 px, 1000 x 1000 px, sigma = 0.5 px, 1 px threshold).

1. verdicts: ``configuration.classify`` after MAGSAC's E (``essential_inliers``) on random
   planar, pure-rotation and general scenes (400 points, 5 % outliers), on scenes with 20 %
   of the points moved 20-40 % in depth off the plane, and with 2-15 % off it; the counts of
   each verdict and the H/E inlier ratio (min, median, max).
2. speed, one core: planar_motion (LM) + planar_covariance + classify at n = 1e3, 1e4, 1e5
   (best of 3).
3. ambiguity: on random noisy planes (tilt ~0.35 rad, rotation up to 15 deg, T-hat in any
   direction), how often the plane-faces-camera-1 rule picks the true decomposition, and
   whether each wrong pick is flagged ``ambiguous`` with the true one as the alternative.

Usage: OMP_NUM_THREADS=1 python bench/bench_planar_synthetic.py [--scale S]
(--scale multiplies the scene counts; 1 = 500 per kind as in bench/README.md).
"""

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))   # the scene generator the tests use

from twoview_cli.configuration import classify  # noqa: E402
from twoview_cli.correspondences import essential_inliers  # noqa: E402
from twoview_cli.metrics import rotation_error_deg  # noqa: E402
from twoview_cli.motion.planar import planar_covariance, planar_motion  # noqa: E402

from planar_scenes import F_PX, make_pixel_scene  # noqa: E402

THRESHOLD_N = 1.0 / F_PX


def verdicts(seed, kind, n_scenes, off_plane=0.0):
    """-> (Counter of verdicts, H/E ratios)."""
    rng = np.random.default_rng(seed)
    out, ratios = Counter(), []
    for _ in range(n_scenes):
        sc = make_pixel_scene(rng, kind, n=400, sigma_px=0.5, off_plane=off_plane, outliers=0.05)
        e = essential_inliers(sc.x1_obs, sc.x2_obs, THRESHOLD_N, seed=0)
        ev = classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX, seed=0)
        out[ev.configuration] += 1
        ratios.append(ev.h_e_ratio)
    return out, np.array(ratios)


def bench_verdicts(scale):
    print("| scenes | verdicts | H/E ratio min-median-max |\n|---|---|---|")
    for label, kind, n, off, seed in (("planar", "planar", 500, 0.0, 1),
                                      ("pure rotation", "rotation", 500, 0.0, 2),
                                      ("general (Sec. V cube)", "general", 500, 0.0, 3),
                                      ("20 % off the plane", "planar", 1000, 0.2, 4)):
        n = max(1, int(n * scale))
        c, r = verdicts(seed, kind, n, off)
        print(f"| {n} {label} | {', '.join(f'{v} {k}' for k, v in c.most_common())} | "
              f"{r.min():.3f}-{np.median(r):.3f}-{r.max():.3f} |", flush=True)
    n = max(1, int(200 * scale))
    shares = []
    for off, seed in ((0.02, 5), (0.05, 6), (0.08, 7), (0.10, 8), (0.15, 9)):
        c, _ = verdicts(seed, "planar", n, off)
        shares.append(f"{100 * c['planar'] / n:.0f}")
    print(f"| {n} each with 2 / 5 / 8 / 10 / 15 % off | planar {' / '.join(shares)} % | — |")


def _dlt(x1, x2):
    H, _ = cv2.findHomography(x1, x2, 0)
    return H


def bench_speed():
    print("\n| n | planar_motion ms | planar_covariance ms | classify ms |\n|---|---|---|---|")
    rng = np.random.default_rng(10)
    for n in (1000, 10000, 100000):
        sc = make_pixel_scene(rng, "planar", n=n, sigma_px=0.5)
        H = _dlt(sc.x1_obs, sc.x2_obs)
        e = np.ones(n, bool)
        t = {"motion": [], "cov": [], "classify": []}
        for _ in range(3):
            t0 = time.perf_counter()
            m = planar_motion(sc.x1_obs, sc.x2_obs, H)
            t1 = time.perf_counter()
            planar_covariance(sc.x1_obs, sc.x2_obs, m, sigma=0.5 / F_PX)
            t2 = time.perf_counter()
            classify(sc.x1_obs, sc.x2_obs, e, THRESHOLD_N, F_PX, seed=0)
            t3 = time.perf_counter()
            for k, v in zip(t, (t1 - t0, t2 - t1, t3 - t2)):
                t[k].append(1e3 * v)
        print(f"| {n} | {min(t['motion']):.1f} | {min(t['cov']):.1f} | {min(t['classify']):.1f} |",
              flush=True)


def bench_ambiguity(scale):
    rng = np.random.default_rng(11)
    n = max(1, int(300 * scale))
    right = flagged_right = wrong_unflagged = n_amb = 0
    for _ in range(n):
        sc = make_pixel_scene(rng, "planar", n=300, sigma_px=0.5)
        m = planar_motion(sc.x1_obs, sc.x2_obs, _dlt(sc.x1_obs, sc.x2_obs))
        n_amb += m.ambiguous
        if rotation_error_deg(m.R, sc.R) < 1.0:
            right += 1
        elif m.ambiguous and rotation_error_deg(m.alternative_R, sc.R) < 1.0:
            flagged_right += 1
        else:
            wrong_unflagged += 1
    print(f"\nambiguity, {n} random planes: the rule picked the true decomposition in {right}; "
          f"of the {n - right} others, {flagged_right} flagged ambiguous with the true one as "
          f"the alternative, {wrong_unflagged} neither; {n_amb} flagged ambiguous in all")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0)
    a = ap.parse_args()
    bench_verdicts(a.scale)
    bench_speed()
    bench_ambiguity(a.scale)


if __name__ == "__main__":
    main()

"""Semi-synthetic planar and pure-rotation pairs: a bundled photograph as the texture of a
plane, rendered from two known poses, through the pipeline's correspondences, the
configuration verdict and the homography solvers; and the verdict on real fountain-P11 pairs.

Image 1 is samples/fountain-P11/0004.jpg itself: camera 1 (K of calib/fountain-P11.yaml)
looking at a plane ``n . X1 = d`` carrying that picture.  Image 2 is warpPerspective of it by
the plane-induced homography ``K (R + T n^T / d) K^-1`` (``x2 = R x1 + T``; T = 0 for a pure
rotation), then both get Gaussian noise and JPEG compression.  The pairs go through
``run_pair`` (DIS flow, forward-backward check, MAGSAC++ E), then ``configuration.classify``
on the used samples and planar_motion / rotation_motion on the homography's inliers.

Usage: python bench/bench_planar.py [--no-fountain]   Prints one row per pair (default
RunOptions: sigma auto, structure noise, correlation inflation), then a summary per kind of
chessboard render (bench_chessboard_renders).
"""

import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))   # the scene and image generators the tests use

from twoview_cli.calibration import read_calibration
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions
from twoview_cli.synthetic import rotation_matrix

from planar_scenes import render_board_and_room, render_plane_pair  # noqa: E402


#: (name, rotation axis, angle deg, T, plane normal, plane distance d, noise grey levels, JPEG q)
CASES = [
    ("planar", (0.2, 1.0, 0.1), 3.0, (0.25, 0.03, 0.05), (0.1, -0.2, 1.0), 3.0, 2.0, 90),
    ("planar-tilted", (1.0, 0.3, 0.0), 2.0, (0.1, -0.15, 0.05), (-0.3, 0.25, 1.0), 3.0, 2.0, 85),
    ("planar-forward", (0.0, 0.0, 1.0), 2.0, (0.05, 0.02, 0.25), (0.0, 0.1, 1.0), 3.0, 3.0, 80),
    ("rotation", (0.2, 1.0, 0.1), 4.0, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 3.0, 2.0, 90),
    ("rotation-roll", (0.1, -0.3, 1.0), 3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 3.0, 3.0, 80),
]


def solve(result):
    """The verdict, the reported motion and its covariance, and the paper's linear estimate of
    one pipeline result (run_pair decides the configuration itself).
    -> (evidence, motion, covariance, linear motion or the motion itself)."""
    return result.configuration, result.motion, result.errors, result.linear or result.motion


def bench_renders(tmp):
    cal = read_calibration(ROOT / "calib/fountain-P11.yaml")
    texture = cv2.imread(str(ROOT / "samples/fountain-P11/0004.jpg"), cv2.IMREAD_COLOR)
    cal = cal.scaled_to(texture.shape[1], texture.shape[0])
    print(f"{'case':>15} | {'verdict':>13} | {'n_E':>4} | {'n_H':>4} | {'ratio':>5} | "
          f"{'H par px':>8} | {'R err':>7} | {'R std':>7} | {'T err':>6} | {'lin R err':>9} | {'s':>4}")
    for name, axis, angle, T, normal, d, noise, q in CASES:
        R, T = rotation_matrix(axis, angle), np.asarray(T, float)
        im1, im2 = render_plane_pair(texture, cal.K, R, T, normal, d, noise, q)
        p1, p2 = Path(tmp) / f"{name}_1.png", Path(tmp) / f"{name}_2.png"
        cv2.imwrite(str(p1), im1)
        cv2.imwrite(str(p2), im2)
        t0 = time.perf_counter()
        r = run_pair(p1, p2, cal, options=RunOptions(crosscheck=False))
        ev, mot, cov, linear = solve(r)
        dt = time.perf_counter() - t0
        er = rotation_error_deg(mot.R, R)
        rs = cov.rotation_std_deg if cov is not None else float("nan")
        et = (translation_error_deg(mot.T, T) if mot.T is not None
              and np.linalg.norm(T) > 0 else float("nan"))
        print(f"{name:>15} | {ev.configuration:>13} | {ev.n_E_inliers:>4} | {ev.n_H_inliers:>4} | "
              f"{ev.h_e_ratio:5.3f} | {ev.homography_parallax_px:8.2f} | {er:7.4f} | {rs:7.4f} | "
              f"{et:6.3f} | {rotation_error_deg(linear.R, R):9.4f} | {dt:4.2f}")


def _chessboard_pair(tex, K, R, T, n, rng, seed, render):
    if render == "room":
        return render_board_and_room(tex, K, R, T, n / np.linalg.norm(n), rng)
    return render_plane_pair(tex, K, R, T, n, 1.0, 2.0, 90, seed=seed,
                             supersample=4 if render == "area" else 1)


def bench_chessboard_renders(tmp, seed=0, render="bicubic"):
    """Each of the 25 bundled chessboard views (calib/chessboard/, 640 x 512) as the texture of
    a plane 1 unit away, seen again after a random stereo-like motion (0.5-3 deg, baseline
    0.05-0.15 mostly sideways, normal tilted ~0.3): the closest stand-in for planar stereo
    pairs.  render: "bicubic" (image 2 one bicubic resampling of image 1, render_plane_pair),
    "area" (both views rendered at 4x and averaged over each pixel, as a sensor integrates),
    "room" (only the board on that plane, the rest on a background plane at 3).  run_pair with
    the default options, cross-check on.  Prints a summary: verdicts, errors, the share within
    2 std, and issue 18's count: wrong = R or T-hat error above 3 std, flagged = degenerate or
    the cross-check disagrees."""
    from twoview_cli.calibration import Calibration
    c = read_calibration(ROOT / "calib/chessboard.yaml")
    cal = Calibration(c.K, np.zeros(5), c.width, c.height)     # rendered without distortion
    rng = np.random.default_rng(seed)
    verdicts, errs, zr, zt, lin, silent, alarms = [], [], [], [], [], [], []
    for i, path in enumerate(sorted((ROOT / "calib/chessboard").glob("*.jpg"))):
        tex = cv2.imread(str(path), cv2.IMREAD_COLOR)
        R = rotation_matrix(rng.normal(size=3), rng.uniform(0.5, 3.0))
        T = np.array([rng.uniform(0.05, 0.15), *rng.normal(scale=0.02, size=2)])
        n = np.array([*rng.normal(scale=0.3, size=2), 1.0])
        im1, im2 = _chessboard_pair(tex, cal.K, R, T, n, rng, i, render)
        cv2.imwrite(str(Path(tmp) / "c1.png"), im1)
        cv2.imwrite(str(Path(tmp) / "c2.png"), im2)
        r = run_pair(Path(tmp) / "c1.png", Path(tmp) / "c2.png", cal, options=RunOptions())
        ev, mot, cov, linear = solve(r)
        verdicts.append(ev.configuration)
        lin.append(rotation_error_deg(linear.R, R))
        errs.append(rotation_error_deg(mot.R, R))
        zr.append(errs[-1] / cov.rotation_std_deg)
        zt.append(translation_error_deg(mot.T, T) / cov.translation_direction_std_deg
                  if mot.T is not None else np.nan)
        wrong = zr[-1] > 3 or zt[-1] > 3
        flagged = bool(r.degenerate) or bool(r.crosscheck is not None and r.crosscheck.disagrees)
        if wrong and not flagged:
            silent.append(f"{i} ({zr[-1]:.1f}, {zt[-1]:.1f})")
        if flagged and not wrong:
            alarms.append(str(i))
    zr, zt = np.array(zr), np.array(zt)
    print(f"\nchessboard textures, {render} render, {len(errs)} pairs: verdicts "
          f"{ {v: verdicts.count(v) for v in sorted(set(verdicts))} }; rotation error median "
          f"{np.median(errs):.4f} deg, max {np.max(errs):.4f} deg; within 2 std R "
          f"{np.mean(zr <= 2):.0%}, T-hat {np.mean(zt[np.isfinite(zt)] <= 2):.0%} (median "
          f"error / std {np.median(zr):.2f}, {np.nanmedian(zt):.2f}); wrong beyond 3 std and "
          f"unflagged: {len(silent)} {' '.join(silent)}; flagged, not wrong: {len(alarms)} "
          f"{' '.join(alarms)}; the paper's linear estimate on E's inliers: median "
          f"{np.median(lin):.3f} deg")


def bench_fountain():
    from twoview_cli.calibration import Calibration
    from twoview_cli.ground_truth import load_ground_truth
    data = ROOT.parent / "shared/data/fountain-P11"
    if not data.exists():
        print(f"{data} not found: fountain verdicts skipped")
        return
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    cal = Calibration(gt[names[0]][0], np.zeros(5), 1536, 1024)
    pairs = [(names[i], names[i + k]) for k in (1, 2, 3) for i in range(0, len(names) - k, 1 if k == 1 else 3)]
    print(f"\n{'fountain pair':>19} | {'verdict':>8} | {'n_E':>4} | {'n_H':>4} | {'ratio':>5} | {'par px':>6}")
    for a, b in pairs:
        r = run_pair(data / "images" / a, data / "images" / b, cal, options=RunOptions(crosscheck=False))
        ev = r.configuration
        print(f"{a + ' ' + b:>19} | {ev.configuration:>8} | {ev.n_E_inliers:>4} | {ev.n_H_inliers:>4} | "
              f"{ev.h_e_ratio:5.3f} | {ev.median_parallax_px:6.2f}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        bench_renders(tmp)
        for render in ("bicubic", "area", "room"):
            bench_chessboard_renders(tmp, render=render)
    if "--no-fountain" not in sys.argv:
        bench_fountain()

"""The planar path's error bars on real planar pairs: the chessboard set (25 views of a 6 x 9
inner-corner board, 640 x 512, one fixed camera, the board moved by hand).

Ground truth: OpenCV calibrates the camera on all 25 views (calibrateCameraExtended, which
also gives the intrinsics' std); each view's board pose is solvePnP's (x_cam = R_i X + t_i),
and the relative motion of a pair (i, j), ``x_j = R x_i + T``, is ``R = R_j R_i^T``,
``T = t_j - R t_i``.  The ground truth's own error is the spread of that relative motion when
the detected corners are perturbed by the calibration's residual noise and the poses re-solved
(200 draws, the intrinsics held fixed).

Estimate: the pipeline's stages, called directly, because the camera is fixed and the board
moves, so the image's static background does not follow the board's motion: the correspondence
stage (DIS, guidance, forward-backward check, per-point shapes) on the whole images, then only
the samples on the board in both images (the board's squares, from its detected corners) go to
MAGSAC's E, the configuration verdict (printed), and the planar path
(``estimation.estimate_homography``), even where the verdict is not "planar": the verdict is
reported, not obeyed.  The noise model is the run's defaults (structure-tensor shapes,
correlation inflation) with the calibration's intrinsics std.

Coverage: the share of pairs whose error is within 2 sigma, sigma = sqrt(sigma_hat^2 +
sigma_gt^2), counted over the pairs whose ground truth is finer than sigma_hat.  For a correct
Gaussian model: 99.3 % for the rotation (3 dof, sigma_hat = sqrt(trace)), 98.2 % for the
translation direction (2 dof).

Usage: python bench/bench_planar_real.py [DATA_DIR] [--max-rotation DEG] [--limit N]
"""

import argparse
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from twoview_cli.calibration import Calibration, mean_focal_px
from twoview_cli.correspondences import find_correspondences
from twoview_cli.errors import EstimationError
from twoview_cli.estimation import IntrinsicsStd, decide_configuration, estimate_homography
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.motion.planar import planar_motion, undecided
from twoview_cli.pipeline import reject_outliers
from twoview_cli.run_options import RunOptions

BOARD = (9, 6)           # inner corners per row, per column (cv2's pattern size)
DRAWS = 200


def detect(paths):
    """Sub-pixel inner corners (54, 2) of every view (None where not found)."""
    out = []
    for p in paths:
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        ok, c = cv2.findChessboardCorners(g, BOARD)
        if ok:
            c = cv2.cornerSubPix(g, c, (5, 5), (-1, -1),
                                 (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4))
        out.append(c.reshape(-1, 2).astype(np.float64) if ok else None)
    return out


def board_points():
    """The board's inner corners (54, 3), square units, z = 0."""
    g = np.mgrid[0:BOARD[0], 0:BOARD[1]].T.reshape(-1, 2)
    return np.column_stack([g, np.zeros(len(g))]).astype(np.float64)


def calibrate(corners, size):
    """-> (Calibration with its intrinsics std, rvecs, tvecs, per-coordinate corner sigma px)."""
    obj = [board_points().astype(np.float32)] * len(corners)
    img = [c.astype(np.float32) for c in corners]
    rms, K, dist, rv, tv, std_i, _, _ = cv2.calibrateCameraExtended(obj, img, size, None, None)
    n = len(corners) * len(obj[0])
    sigma = rms * np.sqrt(n / (n - (9 + 6 * len(corners)) / 2)) / np.sqrt(2)
    cal = Calibration(K=K, dist=dist.ravel(), width=size[0], height=size[1],
                      std=std_i.ravel()[:dist.size + 4])
    return cal, rv, tv, sigma, rms


def pose(c, cal, rv=None, tv=None):
    ok, r, t = cv2.solvePnP(board_points(), c, cal.K, cal.dist, rv, tv, rv is not None)
    return cv2.Rodrigues(r)[0], t.ravel(), r, t


def relative(Ri, ti, Rj, tj):
    R = Rj @ Ri.T
    return R, tj - R @ ti


def gt_draws(corners, cal, sigma, rng):
    """(draws, 25) of (R, t) from corners perturbed by sigma px, poses re-solved."""
    out = []
    for c in corners:
        R0, t0, r, t = pose(c, cal)
        out.append([pose(c + rng.normal(0, sigma, c.shape), cal, r.copy(), t.copy())[:2]
                    for _ in range(DRAWS)])
    return out


def board_mask(c, shape):
    """The board's squares (one square beyond the inner corners) as a uint8 mask."""
    src = board_points()[:, :2]
    Hb, _ = cv2.findHomography(src, c)
    rect = np.array([[-1, -1], [BOARD[0], -1], [BOARD[0], BOARD[1]], [-1, BOARD[1]]], float)
    poly = cv2.perspectiveTransform(rect[None], Hb)[0]
    m = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(m, np.round(poly).astype(np.int32), 1)
    return m


def inside(mask, x):
    ok = np.isfinite(x).all(1)
    xi = np.round(np.nan_to_num(x)).astype(int)
    ok &= (xi[:, 0] >= 0) & (xi[:, 1] >= 0) & (xi[:, 0] < mask.shape[1]) & (xi[:, 1] < mask.shape[0])
    ok[ok] = mask[xi[ok, 1], xi[ok, 0]] > 0
    return ok


def estimate_pair(g1, g2, m1, m2, cal, std, options):
    """The planar path on the board's samples.  -> (verdict, Estimate)."""
    corr = find_correspondences(g1, g2, grid=options.grid, method=options.flow,
                                preset=options.preset, max_side=options.max_side,
                                fb_threshold_px=options.fb_threshold_px,
                                guidance=options.guidance, sampling=options.sampling,
                                fb_check=options.fb_check, seed=options.seed)
    corr = replace(corr, keep=corr.keep & inside(m1, corr.x1_px) & inside(m2, corr.x2_px))
    kept, _ = reject_outliers(corr, cal, cal, options)
    f = mean_focal_px(cal, cal)
    ev = decide_configuration(kept, options.ransac_threshold_px / f, f, options)
    if ev.H is None:
        raise EstimationError("no homography")
    est = estimate_homography(kept, len(corr.x1_px), cal, cal, options, options.alpha_px / f, f,
                              replace(ev, configuration="planar"),
                              IntrinsicsStd(std, None, True))
    m = ev.homography_inliers
    return ev.configuration, est, planar_motion(kept.x1_n[m], kept.x2_n[m], ev.H)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=str(Path(__file__).resolve().parents[1].parent
                                                     / "shared/data/chessboard"))
    ap.add_argument("--max-rotation", type=float, default=30.0)
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--noise", default="structure", choices=("structure", "isotropic"))
    ap.add_argument("--no-inflation", action="store_true")
    ap.add_argument("--no-calibration", action="store_true",
                    help="leave the intrinsics' share out (the planar path before issue 18)")
    a = ap.parse_args()
    paths = sorted(Path(a.data).glob("left*.jpg"))
    greys = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in paths]
    corners = detect(paths)
    keep = [i for i, c in enumerate(corners) if c is not None]
    cal, _, _, sigma_c, rms = calibrate([corners[i] for i in keep], greys[0].shape[::-1])
    print(f"{len(keep)} of {len(paths)} views: RMS {rms:.3f} px, corner sigma {sigma_c:.3f} px, "
          f"fx {cal.K[0, 0]:.1f}, intrinsics std {np.round(cal.std, 4).tolist()}")
    poses = {i: pose(corners[i], cal)[:2] for i in keep}
    draws = dict(zip(keep, gt_draws([corners[i] for i in keep], cal, sigma_c,
                                    np.random.default_rng(0))))
    masks = {i: board_mask(corners[i], greys[i].shape) for i in keep}
    pairs = [(i, j) for i in keep for j in keep if i < j and
             rotation_error_deg(*[relative(*poses[i], *poses[j])[0], np.eye(3)]) <= a.max_rotation]
    pairs = pairs[:a.limit] if a.limit else pairs
    options = RunOptions(crosscheck=False, noise=a.noise, correlated_noise=not a.no_inflation)
    std = None if a.no_calibration else cal.std
    print(f"{len(pairs)} pairs within {a.max_rotation} deg of rotation")
    print(f"{'pair':>7} | {'verdict':>8} | {'used':>4} | {'sigma':>5} | {'infl':>5} | {'R gt':>5} | "
          f"{'R err':>6} | {'R std':>6} | {'R cal':>6} | {'R gtsd':>6} | {'T err':>6} | "
          f"{'T std':>6} | {'T cal':>6} | {'T gtsd':>6} | {'alt R err':>9}")
    rows = []
    for i, j in pairs:
        R, T = relative(*poses[i], *poses[j])
        try:
            verdict, est, pm = estimate_pair(greys[i], greys[j], masks[i], masks[j], cal, std, options)
        except EstimationError as e:
            print(f"{i + 1:>3}-{j + 1:<3} | failed: {e}")
            continue
        gtR = [relative(*draws[i][k], *draws[j][k]) for k in range(DRAWS)]
        sgR = np.sqrt(np.mean([rotation_error_deg(r, R) ** 2 for r, _ in gtR]))
        sgT = np.sqrt(np.mean([translation_error_deg(t, T) ** 2 for _, t in gtR]))
        e, c = est.errors, est.calibration_errors
        row = (rotation_error_deg(est.motion.R, R), e.rotation_std_deg,
               np.nan if c is None else c.rotation_std_deg, sgR,
               translation_error_deg(est.motion.T, T), e.translation_direction_std_deg,
               np.nan if c is None else c.translation_direction_std_deg, sgT, est.noise.inflation, est.noise.sigma_px,
               est.noise_errors.rotation_std_deg, est.noise_errors.translation_direction_std_deg,
               float(verdict == "planar"), float(pm.ambiguous),
               np.nan if not pm.ambiguous else rotation_error_deg(pm.alternative_R, R),
               float(undecided(pm)))
        rows.append(row)
        print(f"{i + 1:>3}-{j + 1:<3} | {verdict[:8]:>8} | {int(est.used.sum()):4d} | "
              f"{row[9]:5.3f} | {row[8]:5.2f} | {rotation_error_deg(R, np.eye(3)):5.1f} | "
              f"{row[0]:6.3f} | {row[1]:6.3f} | {row[2]:6.3f} | {row[3]:6.3f} | {row[4]:6.3f} | "
              f"{row[5]:6.3f} | {row[6]:6.3f} | {row[7]:6.3f} | {row[14]:9.3f}", flush=True)
    summarise(np.array(rows))


def coverage(a, label):
    """Coverage with the total sigma-hat, and with the image-noise share alone, of rows a."""
    if len(a) == 0:
        return
    print(f"{label}, {len(a)} pairs:")
    for name, (err, sd, gt), noise_sd in (("  rotation", a[:, [0, 1, 3]].T, a[:, 10]),
                                          ("  translation", a[:, [4, 5, 7]].T, a[:, 11])):
        fine = gt < sd
        s = np.hypot(sd, gt)
        cov = np.mean(err[fine] <= 2 * s[fine]) if fine.any() else np.nan
        cov_n = np.mean(err[fine] <= 2 * np.hypot(noise_sd, gt)[fine]) if fine.any() else np.nan
        print(f"{name}: {int(fine.sum())} with ground truth finer than sigma-hat; within 2 sigma "
              f"{100 * cov:.0f} % (image-noise share alone: {100 * cov_n:.0f} %); median error / "
              f"sigma {np.median(err[fine] / s[fine]):.2f}")


def summarise(a):
    coverage(a, "all pairs")
    coverage(a[a[:, 12] == 1], "pairs the verdict calls planar")
    coverage(a[(a[:, 12] == 1) & ~(a[:, 14] < 1)],
             "pairs called planar, less those where the other decomposition is the truth")
    coverage(a[(a[:, 12] == 1) & (a[:, 15] == 0)],
             "pairs called planar and not flagged (undecided: degenerate, exit 3)")
    print(f"median inflation {np.median(a[:, 8]):.2f}, median sigma {np.median(a[:, 9]):.3f} px; "
          f"{int(np.sum(a[:, 13]))} flagged ambiguous, of which the alternative is within 1 deg "
          f"of the truth in {int(np.sum(a[:, 14] < 1))}")
    p = a[a[:, 12] == 1]
    for k, name in ((0, "R"), (4, "T-hat")):
        wrong = p[:, k] > 3 * np.hypot(p[:, k + 1], p[:, k + 3])
        print(f"called planar: {name} error > 3 sigma (ground truth's in quadrature) {int(wrong.sum())}, "
              f"of them undecided (degenerate) {int(np.sum(wrong & (p[:, 15] == 1)))}; undecided "
              f"and not wrong {int(np.sum(~wrong & (p[:, 15] == 1)))}")


if __name__ == "__main__":
    main()

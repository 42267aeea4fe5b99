"""Overlap and conditioning evidence on real overlapping pairs against pairs that do not overlap.

Cases (built here; the real photographs from ../shared/data):
  overlap   fountain-P11 (i, i+k), k = 1..5; the chessboard views (i, i+1) and (i, i+3); the
            Sony panorama's neighbours (DSC07325..DSC07336) with its calib.yaml.
  noise     two independent noise images (white, and blurred by a Gaussian of 2 px), 640x480.
  mirror    an image against its left-right mirror image (fountain, chessboard, panorama),
            fountain 0004 upside down, and a neighbour mirrored (fountain 4 vs 5, chessboard
            11 vs 12, Sony 28 vs 29, grail 3 vs 4).
  unrelated fountain vs chessboard vs panorama vs grail (each with its own calibration),
            DSC07320 vs DSC07325, and views of one scene too far apart to overlap (fountain
            0-10, Sony 25-30 and 28-32, grail 0-5 and 3-8 at f = 760 px).
Each pair goes through the pipeline's own stages (pipeline.load_pair, pair_correspondences,
reject_outliers, overlap.overlap_evidence, with its mirror test) with the default RunOptions, then, where at least 8
samples survive, the estimation stage: the linear (Section II) vs refined disagreement over its
sigma and the points behind a camera (the conditioning evidence of conditioning.py).

Usage: nice python bench/bench_overlap.py [--quick]   Prints one row per pair, then the
distributions per group (min / median / max).
"""

import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"

from twoview_cli.calibration import Calibration, mean_focal_px, read_calibration
from twoview_cli.conditioning import assess, linear_disagreement
from twoview_cli.flow_resolution import pair_correspondences
from twoview_cli.errors import EstimationError
from twoview_cli.estimation import estimate
from twoview_cli.overlap import is_mirrored, overlap_evidence, overlaps
from twoview_cli.pipeline import intrinsics_std, load_pair, reject_outliers
from twoview_cli.run_options import RunOptions

FOUNTAIN = DATA / "fountain-P11" / "images"
CHESS = DATA / "chessboard"
SONY = DATA / "panorama-sony-a6300"
GRAIL = DATA / "panorama-grail" / "images"


def guessed(width, height, f):
    """A calibration with focal f px, principal point at the centre, no distortion."""
    K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])
    return Calibration(K=K, dist=np.zeros(5), width=width, height=height)


def cases(tmp: Path, quick: bool):
    """-> list of (group, name, path1, path2, cal1, cal2 or None)."""
    fcal = read_calibration(ROOT / "calib" / "fountain-P11.yaml")
    ccal = read_calibration(ROOT / "calib" / "chessboard.yaml")
    scal = read_calibration(SONY / "calib.yaml")
    gcal = guessed(384, 512, 628.0)
    fimg = sorted(FOUNTAIN.glob("*.jpg"))
    cimg = sorted(CHESS.glob("*.jpg"))
    simg = sorted((SONY / "images").glob("DSC073[23]*.JPG"))[1:]
    out = []
    step = 3 if quick else 1
    for k in range(1, 6):
        out += [("overlap", f"fountain {i}-{i + k}", fimg[i], fimg[i + k], fcal, None)
                for i in range(0, len(fimg) - k, step)]
    for k in (1, 3):
        out += [("overlap", f"chess {i + 1}-{i + 1 + k}", cimg[i], cimg[i + k], ccal, None)
                for i in range(0, len(cimg) - k, 2 * step)]
    out += [("overlap", f"sony {a.stem[-2:]}-{b.stem[-2:]}", a, b, scal, None)
            for a, b in list(zip(simg, simg[1:]))[::step]]
    for seed in range(2 if quick else 4):
        rng = np.random.default_rng(seed)
        for blur, shape in ((0, (480, 640)), (1, (1024, 1536)), (3, (600, 400)), (0, (600, 400)),
                            (2, (480, 640)), (0, (1024, 1536))):
            ims = []
            for j in range(2):
                im = rng.uniform(0, 255, shape).astype(np.float32)
                if blur:
                    im = cv2.GaussianBlur(im, (0, 0), blur)
                    im = (im - im.mean()) / im.std() * 50 + 128
                p = tmp / f"noise{seed}_{blur}_{shape[0]}_{j}.png"
                cv2.imwrite(str(p), np.clip(im, 0, 255).astype(np.uint8))
                ims.append(p)
            out.append(("noise", f"noise {shape[1]}x{shape[0]} {seed} blur {blur}", ims[0], ims[1],
                        guessed(shape[1], shape[0], 0.9 * shape[1]), None))
    for name, p, cal in (("fountain", fimg[4], fcal), ("fountain", fimg[8], fcal),
                         ("chess", cimg[0], ccal), ("chess", cimg[10], ccal),
                         ("sony", simg[3], scal), ("grail", sorted(GRAIL.glob("*.jpg"))[5], gcal)):
        m = tmp / f"mirror_{p.stem}.png"
        cv2.imwrite(str(m), cv2.flip(cv2.imread(str(p)), 1))
        out.append(("mirror", f"mirror {name} {p.stem}", p, m, cal, None))
    g = sorted(GRAIL.glob("*.jpg"))
    for name, p, q, code, cal in (("fountain 0004 upside down", fimg[4], fimg[4], 0, fcal),
                                  ("fountain 4 vs mirror 5", fimg[4], fimg[5], 1, fcal),
                                  ("chess 11 vs mirror 12", cimg[10], cimg[11], 1, ccal),
                                  ("sony 28 vs mirror 29", simg[3], simg[4], 1, scal),
                                  ("grail 3 vs mirror 4", g[3], g[4], 1, guessed(384, 512, 760.0))):
        m = tmp / f"flip{code}_{q.stem}.png"
        cv2.imwrite(str(m), cv2.flip(cv2.imread(str(q)), code))
        out.append(("mirror", name, p, m, cal, None))
    scenes = [("fountain", fimg[5], fcal), ("chess", cimg[5], ccal), ("sony", simg[5], scal),
              ("grail", sorted(GRAIL.glob("*.jpg"))[3], gcal)]
    for i, (na, pa, ca) in enumerate(scenes):
        for nb, pb, cb in scenes[i + 1:]:
            out.append(("unrelated", f"{na} vs {nb}", pa, pb, ca, cb))
    out.append(("unrelated", "sony 20 vs 25", SONY / "images" / "DSC07320.JPG",
                SONY / "images" / "DSC07325.JPG", scal, None))
    g = sorted(GRAIL.glob("*.jpg"))
    out += [("unrelated", "fountain 0 vs 10", fimg[0], fimg[10], fcal, None),   # the same scene,
            ("unrelated", "sony 25 vs 30", simg[0], simg[5], scal, None),       # views that do
            ("unrelated", "sony 28 vs 32", simg[3], simg[7], scal, None),       # not overlap
            ("unrelated", "grail 0 vs 5", g[0], g[5], guessed(384, 512, 760.0), None),
            ("unrelated", "grail 3 vs 8", g[3], g[8], guessed(384, 512, 760.0), None)]
    return out


def chess_pose(path, cal):
    """World (board) to camera pose of a chessboard view by PnP: (R (3, 3), t (3,)) or None."""
    g = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    ok, c = cv2.findChessboardCorners(g, (9, 6))
    if not ok:
        return None
    c = cv2.cornerSubPix(g, c, (11, 11), (-1, -1), (3, 30, 1e-3))
    obj = np.zeros((54, 3))
    obj[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2)
    _, r, t = cv2.solvePnP(obj, c, cal.K, cal.dist)
    return cv2.Rodrigues(r)[0], t.ravel()


def truth(p1, p2, cal):
    """Ground-truth x2 = R x1 + T of a fountain pair (cameras.json) or a chessboard pair (the
    board's PnP poses: the camera is fixed, the board moves); None for the others."""
    from twoview_cli.ground_truth import load_ground_truth, relative_motion
    p1, p2 = Path(p1), Path(p2)
    if p1.parent == FOUNTAIN == p2.parent:
        return relative_motion(load_ground_truth(FOUNTAIN.parent / "cameras.json"), p1.name, p2.name)
    if p1.parent == CHESS == p2.parent:
        a, b = chess_pose(p1, cal), chess_pose(p2, cal)
        if a is not None and b is not None:
            R = b[0] @ a[0].T
            return R, b[1] - R @ a[1]
    return None


def measure(p1, p2, cal1, cal2, options):
    """-> dict of the evidence of one pair (the pipeline's stages, module docstring)."""
    pair, c1, c2 = load_pair(p1, p2, cal1, cal2, options.max_pixels, options.max_side)
    o = options.at_flow_scale(pair.scale)          # its thresholds in full-size pixels, as run_pair
    corr = pair_correspondences(pair, o.fb_threshold_px, grid=o.grid, method=o.flow,
                                preset=o.preset, guidance=o.guidance, sampling=o.sampling,
                                fb_check=o.fb_check, seed=o.seed)
    row = {}
    try:
        kept, _ = reject_outliers(corr, c1, c2, o)
        ess = kept.essential
    except EstimationError:
        kept, ess = None, np.zeros(int(corr.keep.sum()), bool)
    ev = overlap_evidence(len(corr.x1_px), corr.keep, ess, corr.guidance)
    row.update(kept=ev.kept_fraction, inl=ev.inlier_fraction, ratio=ev.inlier_ratio,
               sift=ev.guidance_inliers, kind=ev.guidance, refused=not overlaps(ev),
               dF=np.nan if ev.mirror is None else ev.mirror.direct_inliers,
               mH=np.nan if ev.mirror is None else ev.mirror.mirrored_inliers,
               mirrored=is_mirrored(ev.mirror))
    if kept is None:
        return row
    f = mean_focal_px(c1, c2)
    est = estimate(kept, len(corr.x1_px), c1, c2, o, o.alpha_px / f, o.ransac_threshold_px / f,
                   f, intrinsics_std(c1, c2, cal2 is None, o))
    gt = truth(p1, p2, cal1)
    if gt is not None:
        from twoview_cli.metrics import rotation_error_deg, translation_error_deg
        er = rotation_error_deg(est.motion.R, gt[0])
        et = None if est.motion.T is None else translation_error_deg(est.motion.T, gt[1])
        row["eR"] = er
        if est.errors is not None:
            row["eR/s"] = er / est.errors.rotation_std_deg
            row["eT/s"] = et / est.errors.translation_direction_std_deg if et is not None else np.nan
    row["config"] = "none" if est.configuration is None else est.configuration.configuration
    row["neg"] = "negative_depths" in est.motion.flags
    if est.linear is not None and est.linear_errors is not None and est.errors is not None:
        row["zR"], row["zT"] = linear_disagreement(est)
    if est.linear_determined:
        row["weak"] = assess(est, ev.inlier_fraction).weak
    return row


def fmt(v):
    if isinstance(v, (bool, np.bool_)):
        return "y" if v else "."
    if isinstance(v, float):
        return f"{v:7.3f}"
    return f"{v!s:>7}"


def main():
    quick = "--quick" in sys.argv
    options = RunOptions(crosscheck=False)
    keys = ("kept", "inl", "ratio", "sift", "dF", "mH", "mirrored", "kind", "refused", "config", "neg", "zR", "zT", "weak", "eR", "eR/s", "eT/s")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for group, name, p1, p2, c1, c2 in cases(Path(tmp), quick):
            r = measure(p1, p2, c1, c2, options)
            rows.append((group, r))
            print(f"{group:9s} {name:28s} " + " ".join(f"{k}={fmt(r.get(k, '-'))}" for k in keys),
                  flush=True)
    print()
    print("| group | pairs | kept fraction | E inliers / samples | E inliers / kept | SIFT H inliers | "
          "direct F inliers | mirrored H inliers | mirrored / direct | refused (as mirror) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for g in ("overlap", "noise", "mirror", "unrelated"):
        rs = [r for gg, r in rows if gg == g]
        def q(k):
            v = np.array([r[k] for r in rs], float)
            v = v[np.isfinite(v)]
            return "n/a" if not len(v) else f"{v.min():.3f} / {np.median(v):.3f} / {v.max():.3f}"
        for r in rs:
            r["m/d"] = r["mH"] / max(r["dF"], 1)
        print(f"| {g} | {len(rs)} | {q('kept')} | {q('inl')} | {q('ratio')} | {q('sift')} | "
              f"{q('dF')} | {q('mH')} | {q('m/d')} | {sum(r['refused'] for r in rs)}/{len(rs)} "
              f"({sum(r['mirrored'] for r in rs)}) |")


if __name__ == "__main__":
    main()

"""Correspondence stage on synthetic warps of a real 1536 x 1024 fountain-P11 view (known
flow), a 6000 x 4000 synthetic pair (time, peak memory), and the honesty of per-point noise
(triplet closure on the real fountain-P11 sequence).

Usage: python bench/bench_correspondences.py [DATA_DIR]   (default ../shared/data/fountain-P11)
Sections: epe (end-point error per setting), dis (DIS parameters), noise (coverage of the
whitened errors), timing (best of 7 per stage), large (6000 x 4000), closure (R02 vs R12 R01).  One run, not a test.
"""

import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

import twoview_cli.correspondences.flow as F
from twoview_cli.correspondences.guidance import apply_homography, warp_to_image1
from twoview_cli.correspondences.subpixel import lk_track
from twoview_cli.correspondences.synthetic_warp import depth_pair, homography_pair, similarity

DATA = Path(__file__).resolve().parents[1].parent / "shared/data/fountain-P11"
K = np.array([[1379.74, 0, 760.095], [0, 1382.08, 503.155], [0, 0, 1.0]])
SETTINGS = {
    "today: no guidance, cell centres, dense FB": dict(guidance="none", sampling="grid",
                                                       fb_check="dense"),
    "guided, cell centres": dict(sampling="grid"),
    "guided, textured (default)": dict(),
    "guided, textured, + LK 21x21 at full size": dict(subpixel="lk"),
    "guided, textured, dense FB": dict(fb_check="dense"),
}


def depth(x):
    bump = np.exp(-((x[:, 0] - 700) ** 2 + (x[:, 1] - 500) ** 2) / (2 * 250 ** 2))
    return 10 + 3 * bump + 0.002 * x[:, 0]


def pairs(img):
    rng = np.random.default_rng(0)
    out = {}
    for tag, kw in (("clean", {}), ("noise 2 + JPEG 90", dict(noise_std=2, jpeg_quality=90))):
        out[f"homography small, {tag}"] = homography_pair(
            img, similarity(img.shape, 2, 1.02, 25, -10, (1e-5, 0)), rng=rng, **kw)
        out[f"homography large, {tag}"] = homography_pair(
            img, similarity(img.shape, 8, 1.1, 60, -40, (2e-5, 1e-5)), rng=rng, **kw)
        out[f"depth, {tag}"] = depth_pair(
            img, K, Rotation.from_rotvec([0.02, -0.1, 0.03]).as_matrix(),
            np.array([1.0, 0.1, 0.2]), depth, rng=rng, **kw)
    return out


def find(grey1, grey2, subpixel="none", **kw):
    """find_correspondences(grey1, grey2, **kw); with subpixel "lk" the step measured here and
    kept off: LK again at full size from the flow's x2 (not after an interpolated map), timed
    as "subpixel".  Samples LK loses become "out_of_image", as they were in the package."""
    c = F.find_correspondences(grey1, grey2, **kw)
    if subpixel != "lk" or c.guidance.kind == "interpolated":
        return c
    t0, H = time.perf_counter(), c.guidance.H
    a2 = warp_to_image1(grey2, H, grey1.shape)
    x2 = apply_homography(H, lk_track(grey1, a2, c.x1_px,
                                      apply_homography(np.linalg.inv(H), c.x2_px)))
    inside = np.isfinite(x2).all(1)
    reason = np.where(c.keep, "", np.where(inside, "forward_backward", "out_of_image"))
    rejected = {"out_of_image": int((~inside).sum()),
                "forward_backward": int((inside & ~c.keep).sum())}
    return replace(c, x2_px=x2, reason=reason.astype("<U16"), rejected=rejected,
                   fb_error_px=np.where(inside, c.fb_error_px, np.nan),
                   timing_s={**c.timing_s, "subpixel": time.perf_counter() - t0})


def epe(pair, **kw):
    c = find(pair.image1, pair.image2, grid=(40, 30), **kw)
    e = np.linalg.norm(c.x2_px - pair.to2(c.x1_px), axis=1)
    return c, e


def section_epe(ps):
    print("\n## end-point error of the kept samples vs known flow (px), 40 x 30 samples")
    print("| setting | pair | kept | median | p90 | max | s (corr. stages) |\n|---|---|---|---|---|---|---|")
    for label, kw in SETTINGS.items():
        for name, p in ps.items():
            c, e = epe(p, **kw)
            k = e[c.keep]
            print(f"| {label} | {name} | {c.keep.sum()} | {np.median(k):.3f} | "
                  f"{np.percentile(k, 90):.3f} | {k.max():.2f} | {sum(c.timing_s.values()):.3f} |")


def section_dis(ps):
    print("\n## DIS parameters (guided, textured), noisy pairs: median / p90 EPE px, flow s")
    print("| DIS | H small | H large | depth |\n|---|---|---|---|")
    orig = F.compute_flow
    variants = {"medium (finest scale 1, 5 var. iters, stride 3, patch 8)": {},
                "finest scale 0": dict(setFinestScale=0),
                "15 variational iterations": dict(setVariationalRefinementIterations=15),
                "patch stride 2": dict(setPatchStride=2), "patch 12": dict(setPatchSize=12)}
    for label, setters in variants.items():
        def flow(a, b, method="dis", preset="medium", setters=setters):
            dis = cv2.DISOpticalFlow_create(2)
            for k, v in setters.items():
                getattr(dis, k)(v)
            return dis.calc(a, b, None)
        F.compute_flow = flow
        cells = []
        for name, p in ps.items():
            if "noise" in name:
                c, e = epe(p)
                cells.append(f"{np.median(e[c.keep]):.3f} / {np.percentile(e[c.keep], 90):.3f}"
                             f" / {c.timing_s['flow']:.2f}")
        print(f"| {label} | " + " | ".join(cells) + " |")
    F.compute_flow = orig


def section_noise(ps):
    print("\n## noise shapes: whitened errors of the default setting, sigma fitted per pair")
    print("| pair | model | within 68 % | 95 % | 99 % | rank corr. predicted var vs e² |\n|---|---|---|---|---|---|")
    from scipy.stats import spearmanr
    q = np.array([2.279, 5.991, 9.210])                     # chi2(2) quantiles
    for name, p in ps.items():
        if "noise" not in name:
            continue
        c, e = epe(p)
        k = c.keep
        d = (c.x2_px - p.to2(c.x1_px))[k]
        for model, S in (("isotropic", np.broadcast_to(np.eye(2), (k.sum(), 2, 2))),
                         ("structure tensor", c.cov1_px[k] + c.cov2_px[k])):
            m = np.einsum("ni,nij,nj->n", d, np.linalg.inv(S), d)
            z = m / (np.mean(m) / 2)                         # sigma^2 by maximum likelihood
            cov = [np.mean(z <= qq) for qq in q]
            rho = (spearmanr(np.trace(S, axis1=1, axis2=2), np.sum(d ** 2, 1)).statistic
                   if model != "isotropic" else float("nan"))      # constant for isotropic
            print(f"| {name} | {model} | {cov[0]:.2f} | {cov[1]:.2f} | {cov[2]:.2f} | {rho:.2f} |")


def large_child(p1, p2, Hpath, kw):
    """Run in a fresh process: load, correspondences, EPE, time, peak RSS."""
    g1 = cv2.imread(p1, cv2.IMREAD_GRAYSCALE)
    g2 = cv2.imread(p2, cv2.IMREAD_GRAYSCALE)
    H = np.load(Hpath)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    c = find(g1, g2, grid=(40, 30), **kw)
    wall = time.perf_counter() - t0
    q = c.x1_px @ H[:, :2].T + H[:, 2]
    e = np.linalg.norm(c.x2_px - q[:, :2] / q[:, 2:], axis=1)[c.keep]
    print(json.dumps(dict(wall=wall, stages=c.timing_s, kept=int(c.keep.sum()),
                          median=float(np.median(e)), p90=float(np.percentile(e, 90)),
                          rss_before_mb=rss0,
                          rss_peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))


def section_large(img):
    print("\n## 6000 x 4000 (fountain 0005 upsampled, homography warp, noise 2 + JPEG 90)")
    W, Hh = 6000, 4000
    big = cv2.resize(img, (W, Hh), interpolation=cv2.INTER_CUBIC)
    H = similarity((Hh, W), 5, 1.05, 200, -150, (1e-6, 5e-7))
    b2 = cv2.warpPerspective(big, H, (W, Hh), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    rng = np.random.default_rng(1)
    print("| setting | kept | median EPE px | p90 | stages s | wall s | peak RSS MB (after load) |\n|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, a in enumerate((big, b2)):
            a = np.clip(a + rng.normal(0, 2, a.shape), 0, 255).astype(np.uint8)
            cv2.imwrite(f"{tmp}/{i}.jpg", a, [cv2.IMWRITE_JPEG_QUALITY, 90])
        np.save(f"{tmp}/H.npy", H)
        for kw in (dict(max_side=1536), dict(max_side=1536, subpixel="lk"), dict(max_side=2048), {}):
            code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
                    f"import bench_correspondences as b; b.large_child({tmp!r} + '/0.jpg', "
                    f"{tmp!r} + '/1.jpg', {tmp!r} + '/H.npy', {kw!r})")
            r = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                          text=True, check=True).stdout.strip().splitlines()[-1])
            print(f"| {kw or 'full size'} | {r['kept']} | {r['median']:.3f} | {r['p90']:.3f} | "
                  f"{sum(r['stages'].values()):.2f} | {r['wall']:.2f} | {r['rss_peak_mb']:.0f} "
                  f"({r['rss_before_mb']:.0f}) |")


def section_timing(data, repeats=7):
    """Best of `repeats` per stage (the machine is shared: the minimum is the least disturbed)."""
    print(f"\n## seconds per stage, 1536 x 1024 fountain pairs, best of {repeats}")
    print("| pair | setting | guidance | sampling | flow | forward-backward | noise | sum |")
    print("|---|---|---|---|---|---|---|---|")
    for a, b in (("0000", "0001"), ("0003", "0006"), ("0005", "0010")):
        g1, g2 = (cv2.imread(str(Path(data) / "images" / f"{n}.jpg"), cv2.IMREAD_GRAYSCALE)
                  for n in (a, b))
        for label in ("today: no guidance, cell centres, dense FB", "guided, textured (default)"):
            ts = [find(g1, g2, grid=(40, 30), **SETTINGS[label]).timing_s
                  for _ in range(repeats)]
            best = {k: min(t[k] for t in ts) for k in ts[0]}
            print(f"| {a}-{b} | {label} | " + " | ".join(f"{best[k]:.3f}" for k in (
                "guidance", "sampling", "flow", "forward_backward", "noise"))
                  + f" | {min(sum(t.values()) for t in ts):.3f} |")


def main(data=DATA):
    img = cv2.imread(str(Path(data) / "images" / "0005.jpg"), cv2.IMREAD_GRAYSCALE)
    ps = pairs(img)
    section_epe(ps)
    section_dis(ps)
    section_noise(ps)
    section_timing(data)
    section_large(img)
    from closure import section_closure
    section_closure(Path(data))


if __name__ == "__main__":
    main(*sys.argv[1:])

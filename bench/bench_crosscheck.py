"""The independent cross-check (twoview_cli/crosscheck/) on fountain-P11 at spacings 1-5:
false alarms on the untouched pairs, faults caught, the check's own error against ground
truth, and its cost.

Usage: python bench/bench_crosscheck.py [--data DIR] [--calib YAML] [--spacings 1,2,3,4,5]
       [--sides 640,1024,full] [--max-pairs N]

Faults, injected into the flow's correspondences (x2_px, image-2 pixels), never into the
check's SIFT matches: "scale" = x2 scaled by 1% about the image centre; "shear_x" = a
horizontal shear of 1 px at the top and bottom edges, x2 += (y2 - cy) / (H / 2) px; "shear_y" a
vertical one of 1 px at the left and right edges, y2 += (x2 - cx) / (W / 2) px.  Each --sides
entry is one way of making the check's matches: "guidance" = the guidance stage's own SIFT
matches (640 px, 2000 features: what run_pair shares), or SIFT at that longest side (2000
features at 640 px, 4000 at 1024, 8000 at full size).  "pipeline" rows, added when "guidance"
and 1024 were both run: what run_pair does, the guidance's matches where COLMAP keeps
MIN_SHARED_INLIERS of them, else SIFT at 1024 (its cost then includes the first try).  Verdicts
for each inflation of the check's std in INFLATIONS (the default, crosscheck.check.INFLATION).  Cost: seconds of the check per pair (SIFT +
COLMAP + covariance + rule; the guidance's matches cost nothing more), wall and CPU (process)
time, this process on one OpenCV thread.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from twoview_cli import pipeline
from twoview_cli.calibration import load_image, read_calibration
from twoview_cli.crosscheck import matches_from_guidance, sift_matches
from twoview_cli.crosscheck.check import INFLATION, MIN_SHARED_INLIERS, check_pose, verdict
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.run_options import RunOptions

from bench_fountain import GT_FLOOR_DEG

ROOT = Path(__file__).resolve().parents[1]
FEATURES = {640: 2000, 1024: 4000, None: 8000}
FAULTS = ("none", "scale", "shear_x", "shear_y")
#: The ground truth's own error (R, T-hat; deg) by spacing, bench_gt_floor.py run on spacings
#: 1-2, 3 and 4-5 (bench/README.md): it grows with the spacing in rotation (an error of the
#: ground truth's K scales the rotation angle).
GT_FLOOR_BY_SPACING_DEG = {1: GT_FLOOR_DEG, 2: GT_FLOOR_DEG, 3: (0.035, 0.028),
                           4: (0.072, 0.063), 5: (0.072, 0.063)}
INFLATIONS = tuple(sorted({1.0, 2.0, 3.0, 4.0, 6.0, INFLATION}))


def fault(kind, shape):
    """x2_px (N, 2) -> perturbed copy, for an image of shape (H, W)."""
    h, w = shape
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    if kind == "scale":
        return lambda x: c + 1.01 * (x - c)
    if kind == "shear_x":
        return lambda x: x + np.stack([(x[:, 1] - c[1]) / (h / 2), 0 * x[:, 1]], axis=1)
    if kind == "shear_y":
        return lambda x: x + np.stack([0 * x[:, 0], (x[:, 0] - c[0]) / (w / 2)], axis=1)
    return lambda x: x


def run_twoview(img1, img2, cal, kind, shape):
    """run_pair without its cross-check, the flow's x2_px perturbed by ``kind``.
    -> (PairResult, the correspondence stage's Guidance: its SIFT matches are the check's)."""
    real, f = pipeline.pair_correspondences, fault(kind, shape)
    seen = []

    def perturbed(*a, **k):
        corr = real(*a, **k)
        seen.append(corr.guidance)
        from dataclasses import replace
        return replace(corr, x2_px=f(corr.x2_px))
    pipeline.pair_correspondences = perturbed
    try:
        return pipeline.run_pair(img1, img2, cal, options=RunOptions(crosscheck=False)), seen[0]
    finally:
        pipeline.pair_correspondences = real


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(ROOT.parent / "shared/data/fountain-P11"))
    ap.add_argument("--calib", default=str(ROOT / "calib/fountain-P11.yaml"))
    ap.add_argument("--spacings", default="1,2,3,4,5")
    ap.add_argument("--sides", default="guidance,1024,full")
    ap.add_argument("--max-pairs", type=int, default=0, help="per spacing (0: all)")
    ap.add_argument("--faults", default=",".join(FAULTS[1:]), help="of " + ", ".join(FAULTS[1:]))
    ap.add_argument("--from-log", help="recount the last two tables from the rows a run printed")
    a = ap.parse_args()
    if a.from_log:
        rows = [parse_row(line) for line in Path(a.from_log).read_text().splitlines()
                if line.startswith("k=")]
        faults = tuple(dict.fromkeys(r["fault"] for r in rows))
        for floors in (None, GT_FLOOR_BY_SPACING_DEG):
            silent_wrong(pipeline_rows(rows) or rows, faults, floors)
        return
    import cv2
    cv2.setNumThreads(1)
    data, cal = Path(a.data), read_calibration(a.calib)
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    faults = ("none", *a.faults.split(","))
    sides = [None if s == "full" else s if s == "guidance" else int(s) for s in a.sides.split(",")]
    rows = []
    for k in map(int, a.spacings.split(",")):
        pairs = list(zip(names[:-k], names[k:]))[: a.max_pairs or None]
        for n1, n2 in pairs:
            p1, p2 = data / "images" / n1, data / "images" / n2
            g1, g2 = load_image(p1, 10 ** 9)[0], load_image(p2, 10 ** 9)[0]
            c1, c2 = cal.scaled_to(g1.shape[1], g1.shape[0]), cal.scaled_to(g2.shape[1], g2.shape[0])
            R, T = relative_motion(gt, n1, n2)
            runs = {kind: run_twoview(p1, p2, cal, kind, g2.shape) for kind in faults}
            guide = runs["none"][1]
            runs = {kind: r for kind, (r, _) in runs.items()}
            for side in sides:
                w0, c0 = time.perf_counter(), time.process_time()
                if side == "guidance":      # run_pair shares these: not part of the check's cost
                    m = matches_from_guidance(guide, 0, max(g1.shape))
                else:
                    m = sift_matches(g1, g2, side, FEATURES[side])
                if side == "guidance":
                    w0, c0 = time.perf_counter(), time.process_time()
                check = check_pose(g1, g2, c1, c2, matches=m)
                for kind, r in runs.items():
                    noise = r.errors if r.noise_errors is None else r.noise_errors
                    xs = {f: verdict(check, r.motion, noise, r.linear_determined, f) for f in INFLATIONS}
                    x = xs[INFLATION]
                    if kind == "none":
                        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
                        p = check.pose
                        ce = (np.nan, np.nan) if p is None else (
                            rotation_error_deg(p.R, R), translation_error_deg(p.T, T))
                    rows.append(dict(k=k, pair=f"{n1[:4]}-{n2[:4]}", side=side or "full", fault=kind,
                                     **{f"dis{f:g}": xs[f].disagrees for f in INFLATIONS},
                                     chi2=x.chi2, matches=x.matches,
                                     inliers=x.inliers, err_r=ce[0], err_t=ce[1],
                                     tv_r=rotation_error_deg(r.motion.R, R),
                                     tv_t=translation_error_deg(r.motion.T, T), wall=wall, cpu=cpu,
                                     tv_std_r=r.errors.rotation_std_deg,
                                     tv_std_t=r.errors.translation_direction_std_deg,
                                     degenerate=bool(r.degenerate),
                                     std_r=x.check_rotation_std_deg, std_t=x.check_translation_std_deg))
                    print(" ".join(f"{k_}={v}" if not isinstance(v, float) else f"{k_}={v:.4g}"
                                   for k_, v in rows[-1].items()), flush=True)
    summarize(rows + pipeline_rows(rows), faults)
    for floors in (None, GT_FLOOR_BY_SPACING_DEG):
        silent_wrong(pipeline_rows(rows) or rows, faults, floors)


def parse_row(line):
    """One row as main() prints it: "key=value ..." -> dict (numbers, booleans, strings)."""
    out = {}
    for item in line.split():
        k, v = item.split("=", 1)
        out[k] = v == "True" if v in ("True", "False") else v
        if isinstance(out[k], str):
            try:
                out[k] = float(v) if k != "k" else int(v)
            except ValueError:
                pass
    out["side"] = out["side"] if out["side"] in ("guidance", "full") else int(out["side"])
    return out


def silent_wrong(rows, faults, floors=None):
    """Issue 18's target on these rows: results whose error exceeds 3 sigma-hat (the ground
    truth's own error, bench_gt_floor.py, added in quadrature: GT_FLOOR_DEG at every spacing,
    or floors {spacing: (R, T) deg}) in R or in T-hat, and how many of them nothing flags
    (neither degenerate nor the check's disagreement at INFLATION)."""
    print()
    what = f"{GT_FLOOR_DEG} deg" if floors is None else "its own at each spacing"
    print(f"| fault | pairs | error > 3 std (ground truth's {what} in quadrature) "
          "| of them flagged | unflagged | flagged with error <= 3 std |")
    print("|---|---|---|---|---|---|")
    for f in faults:
        sel = [r for r in rows if r["fault"] == f]
        fl = [GT_FLOOR_DEG if floors is None else floors[r["k"]] for r in sel]
        big = [np.isfinite(r["tv_r"]) and (
               r["tv_r"] > 3 * np.hypot(r["tv_std_r"], g[0])
               or r["tv_t"] > 3 * np.hypot(r["tv_std_t"], g[1])) for r, g in zip(sel, fl)]
        flag = [r["degenerate"] or r[f"dis{INFLATION:g}"] for r in sel]
        print(f"| {f} | {len(sel)} | {sum(big)} | {sum(b and g for b, g in zip(big, flag))} | "
              f"{sum(b and not g for b, g in zip(big, flag))} | "
              f"{sum(g and not b for b, g in zip(big, flag))} |")


def pipeline_rows(rows):
    """run_pair's choice per pair (see the module docstring), from the "guidance" and 1024 rows."""
    by = {(r["pair"], r["side"], r["fault"]): r for r in rows}
    out = []
    for r in rows:
        if r["side"] != "guidance" or (r["pair"], 1024, r["fault"]) not in by:
            continue
        first = by[(r["pair"], "guidance", "none")]
        if first["inliers"] >= MIN_SHARED_INLIERS:
            out.append(dict(r, side="pipeline"))
        else:
            own = by[(r["pair"], 1024, r["fault"])]
            out.append(dict(own, side="pipeline", wall=own["wall"] + first["wall"], cpu=own["cpu"] + first["cpu"]))
    return out


def summarize(rows, faults=FAULTS):
    """One table row per (matches, spacing): counts at the default inflation, and the false
    alarms / faults caught at every inflation."""
    print()
    heads = " | ".join(f"caught {f}" for f in faults[1:])
    print(f"| check's matches | spacing | false alarms | {heads} | check's error R / T (median, max; deg) "
          "| its std R / T (median) | matches / inliers | s/pair wall / CPU |")
    print("|---" * (8 + len(faults) - 1) + "|")
    for side in dict.fromkeys(r["side"] for r in rows):
        for k in [*dict.fromkeys(r["k"] for r in rows), "all"]:
            sel = [r for r in rows if r["side"] == side and (k == "all" or r["k"] == k)]
            by = {f: [r for r in sel if r["fault"] == f] for f in faults}
            u = by["none"]

            def med(key, fn=np.nanmedian):
                return fn([np.nan if r[key] is None else r[key] for r in u])

            def count(f):
                return "/".join(str(sum(r[f"dis{i:g}"] for r in by[f])) for i in INFLATIONS) + f" of {len(by[f])}"
            cells = " | ".join(count(f) for f in faults)
            print(f"| {side} | {k} | {cells} | {med('err_r'):.3f}, {med('err_r', np.nanmax):.3f} / "
                  f"{med('err_t'):.3f}, {med('err_t', np.nanmax):.3f} | {med('std_r'):.3f} / {med('std_t'):.3f} | "
                  f"{med('matches'):.0f} / {med('inliers'):.0f} | {med('wall'):.3f} / {med('cpu'):.3f} |")
    print(f"counts: at inflations {' / '.join(f'{i:g}' for i in INFLATIONS)} of the check's std")


if __name__ == "__main__":
    main()

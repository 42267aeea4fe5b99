"""The configuration verdict on real tripod panoramas with right and wrong focal lengths, and
the focal length the homographies say would make them rotations (configuration.py,
motion/self_calibration.py).

Cases: panorama-sony-a6300 neighbours (DSC07325..DSC07336) with its calib.yaml (EXIF focal
458.8 px), the same with fx, fy scaled by 0.7, and panorama-grail neighbours with a guessed
f = 628 px (principal point at the centre).  Each pair through ``run_pair`` (default options,
no cross-check).

Usage: nice python bench/bench_focal.py [--quick]   One row per pair, then per case the
verdicts and the median / range of focal_for_rotation_px.
"""

import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from twoview_cli.calibration import Calibration, read_calibration
from twoview_cli.errors import EstimationError
from twoview_cli.pipeline import run_pair
from twoview_cli.run_options import RunOptions

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SONY = DATA / "panorama-sony-a6300"
GRAIL = DATA / "panorama-grail" / "images"


def cases(quick: bool):
    """-> {case: [(image1, image2, calibration)]}."""
    sony = read_calibration(SONY / "calib.yaml")
    K = sony.K.copy()
    K[0, 0] *= 0.7                         # fx, fy only: the principal point stays
    K[1, 1] *= 0.7
    low = replace(sony, K=K)
    grail = Calibration(K=np.array([[628.0, 0, 191.5], [0, 628.0, 255.5], [0, 0, 1]]),
                        dist=np.zeros(5), width=384, height=512)
    s = sorted((SONY / "images").glob("DSC073[23]*.JPG"))[1:]
    g = sorted(GRAIL.glob("*.jpg"))
    step = 3 if quick else 1
    sp = list(zip(s, s[1:]))[::step]
    return {"sony calib.yaml": [(a, b, sony) for a, b in sp],
            "sony f x 0.7": [(a, b, low) for a, b in sp],
            "grail f = 628": [(a, b, grail) for a, b in list(zip(g, g[1:]))[::step]]}


def main():
    options = RunOptions(crosscheck=False)
    summary = {}
    for case, pairs in cases("--quick" in sys.argv).items():
        verdicts, focals = Counter(), []
        for a, b, cal in pairs:
            try:
                r = run_pair(a, b, cal, options=options)
            except EstimationError as e:
                verdicts["refused"] += 1
                print(f"{case:16s} {a.stem}-{b.stem}  refused: {e}")
                continue
            e = r.configuration
            shown = e.focal_mismatch and e.configuration in ("pure_rotation", "near_planar")
            tag = e.configuration + (" +focal_mismatch" if shown else "")
            verdicts[tag] += 1
            if np.isfinite(e.focal_for_rotation_px):
                focals.append(e.focal_for_rotation_px)
            print(f"{case:16s} {a.stem}-{b.stem}  {tag:30s} ratio {e.h_e_ratio:.3f}  parallax "
                  f"{e.homography_parallax_px:5.2f} px -> {e.rotation_parallax_px:5.2f} px at f "
                  f"{e.focal_for_rotation_px:6.1f} (calibration {e.focal_px:.1f})  spread "
                  f"{e.rotation_spread:.3f}  exit {3 if r.degenerate else 0}", flush=True)
        summary[case] = (verdicts, focals)
    print("\n| case | pairs | verdicts | focal_for_rotation_px median (min-max) |")
    print("|---|---|---|---|")
    for case, (v, f) in summary.items():
        fs = f"{np.median(f):.0f} ({min(f):.0f}-{max(f):.0f})" if f else "n/a"
        print(f"| {case} | {sum(v.values())} | " + ", ".join(f"{k} {n}" for k, n in v.items())
              + f" | {fs} |")


if __name__ == "__main__":
    main()

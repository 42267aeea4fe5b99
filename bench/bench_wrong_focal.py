"""A wrong focal length, and focal_check.py's verdict (issue 18: no silent wrong result).

Usage: python bench/bench_wrong_focal.py [SCALES] [SETS] [SPACINGS]
  SCALES: comma-separated factors applied to the true focal length (default 1,0.9,1.05,0.8);
  SETS: fountain, fountain-masked, turntable-cylinder (default fountain); SPACINGS: digits
  (default 135).
`run_pair` with the default options but the cross-check (which shares the calibration, so it
cannot see a wrong one), against the ground truth: per scale and set, the focal test's z
(median, max), pairs flagged by it, pairs whose R or T-hat error exceeds 3 x hypot(its std,
the ground truth's own error) and, of those, how many nothing flags.  One run, not a test.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_crosscheck import GT_FLOOR_BY_SPACING_DEG                  # noqa: E402
from bench_objects import build_sets                                  # noqa: E402
from twoview_cli.calibration import Calibration                        # noqa: E402
from twoview_cli.errors import TwoviewError                            # noqa: E402
from twoview_cli.ground_truth import load_ground_truth, relative_motion  # noqa: E402
from twoview_cli.metrics import rotation_error_deg, translation_error_deg  # noqa: E402
from twoview_cli.pipeline import run_pair                              # noqa: E402
from twoview_cli.run_options import RunOptions                         # noqa: E402


def rows(folder: Path, scale: float, spacings, floors):
    gt = load_ground_truth(folder / "cameras.json")
    names = sorted(gt)
    K = gt[names[0]][0].copy()
    K[:2, :2] *= scale
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    for k in spacings:
        fr, ft = floors(k)
        for i in range(len(names) - k):
            a, b = names[i], names[i + k]
            R, T = relative_motion(gt, a, b)
            try:
                r = run_pair(folder / "images" / a, folder / "images" / b, cal,
                             options=RunOptions(crosscheck=False))
            except TwoviewError:
                yield dict(pair=f"{a}-{b}", refused=True)
                continue
            c = r.conditioning
            f = None if c is None else c.focal
            er = rotation_error_deg(r.motion.R, R)
            et = translation_error_deg(r.motion.T, T) if r.motion.T is not None else 0.0
            e = r.errors
            wrong = e is not None and (er > 3 * np.hypot(e.rotation_std_deg, fr)
                                       or et > 3 * np.hypot(e.translation_direction_std_deg, ft))
            yield dict(pair=f"{a}-{b}", refused=False, z=np.nan if f is None else f.z,
                       scale=np.nan if f is None else f.scale, wrong=bool(wrong),
                       focal_flag=bool(c is not None and any("focal length" in x for x in c.reasons)),
                       flagged=bool(r.degenerate), err=(er, et))


def main(scales="1,0.9,1.05,0.8", sets="fountain", spacings="135"):
    print("| set | focal x | pairs | focal z median / max | flagged by it | wrong (> 3 std) | "
          "wrong and unflagged |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        folders = build_sets(sets.split(","), Path(tmp))
        for name, folder in folders.items():
            floors = ((lambda k: (0.0, 0.0)) if name.startswith("turntable")
                      else GT_FLOOR_BY_SPACING_DEG.__getitem__)
            sp = tuple(int(c) for c in spacings) if name == "fountain" else (
                (2, 3, 4, 5) if name == "fountain-masked" else (1,))
            for s in (float(v) for v in scales.split(",")):
                got = [d for d in rows(folder, s, sp, floors) if not d["refused"]]
                z = np.array([d["z"] for d in got], float)
                silent = [d["pair"] for d in got if d["wrong"] and not d["flagged"]]
                print(f"| {name} | {s:g} | {len(got)} | {np.nanmedian(z):.2f} / {np.nanmax(z):.2f} | "
                      f"{sum(d['focal_flag'] for d in got)} | {sum(d['wrong'] for d in got)} | "
                      f"{len(silent)} {' '.join(silent)} |", flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])

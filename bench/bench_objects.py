"""Correspondences where one homography cannot guide (issue 20): `run_pair` on fountain-P11
(spacings 1-5), fountain masked to the sculpture on black (spacings 2-5) and two turntable
renders (25 degrees apart), side by side with PoseLib on full-size SIFT, against ground truth.

Usage: python bench/bench_objects.py [CONFIGS] [SETS] [DATA_DIR] [peers|nopeers]
  CONFIGS: comma-separated indices into CONFIGS (default all); SETS: comma-separated names
  (fountain, fountain-masked, turntable-box, turntable-cylinder; default all).
  CONFIGS "timing": best of 3 seconds per correspondence sub-stage on two pairs per set.
  CONFIGS "trust": the default with the cross-check on, issue 18's count per set and spacing
  ("trust:max_side=192": with integer RunOptions fields changed, the crippled-flow fault test):
  results whose R or T-hat error exceeds 3 x hypot(its std, the ground truth's own error:
  0 for the renders, bench_gt_floor.py's per spacing for fountain) and whether anything
  flags them (refused with exit 3, `degenerate`, or the cross-check disagrees).
Needs the bench extra (poselib).  Prints per set and spacing: pairs posed, median / max errors,
pairs whose rotation error exceeds 3 of its own estimated std, which guidance was used, and the
mean seconds of the correspondence stage.  One run, not a test.
"""

import os
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import twoview_cli.pipeline as pipemod                              # noqa: E402
from bench_peers import poselib_pose                               # noqa: E402
from object_pairs import masked_fountain, turntable                # noqa: E402
from twoview_cli.calibration import Calibration                    # noqa: E402
from twoview_cli.errors import TwoviewError                        # noqa: E402
from twoview_cli.ground_truth import load_ground_truth, relative_motion  # noqa: E402
from twoview_cli.metrics import rotation_error_deg, translation_error_deg  # noqa: E402
from twoview_cli.run_options import RunOptions                     # noqa: E402

DATA = Path(__file__).resolve().parents[1].parent / "shared/data/fountain-P11"
#: RunOptions fields of each configuration (crosscheck off); "_corr": find_correspondences
#: options RunOptions has no field for.
CONFIGS = {
    "previous default (homography, texture per cell)": dict(guidance="homography",
                                                            sampling="texture", sparse="never"),
    "homography, spread": dict(guidance="homography", sparse="never"),
    "auto guidance, spread, no SIFT tracks": dict(sparse="never"),
    "default (auto guidance, spread, SIFT tracks where the flow fails)": dict(),
    "auto guidance, spread, SIFT tracks always": dict(sparse="always"),
    "default + silhouette rule": dict(_corr=dict(silhouette=True)),
}
#: fountain's spacings: FOUNTAIN_SPACINGS="2345" in the environment runs a subset.
SPACINGS = {"fountain": tuple(int(k) for k in os.environ.get("FOUNTAIN_SPACINGS", "12345")),
            "fountain-masked": (2, 3, 4, 5),
            "turntable-box": (1,), "turntable-cylinder": (1,)}


def build_sets(names, root: Path) -> dict[str, Path]:
    out = {}
    for n in names:
        if n == "fountain":
            out[n] = DATA
        elif n == "fountain-masked":
            out[n] = masked_fountain(DATA, root / n)
        else:
            out[n] = turntable(DATA, root / n, n.split("-")[1])
    return out


def run_set(folder: Path, spacings, opts: RunOptions, corr: "dict | None" = None):
    """[(spacing, rot err, transl err, z = rot err / rotation std, guidance, stage s)].
    corr: extra find_correspondences options (those RunOptions has no field for)."""
    gt = load_ground_truth(folder / "cameras.json")
    names = sorted(gt)
    K = gt[names[0]][0]
    cal = Calibration(K, np.zeros(5), 1536, 1024)
    last, orig = {}, pipemod.pair_correspondences

    extra = corr or {}                      # find_correspondences options RunOptions lacks

    def spy(*a, **kw):
        last["c"] = orig(*a, **kw, **extra)
        return last["c"]

    pipemod.pair_correspondences = spy
    rows = []
    try:
        for k in spacings:
            for i in range(len(names) - k):
                a, b = names[i], names[i + k]
                R, T = relative_motion(gt, a, b)
                last.clear()
                try:
                    r = pipemod.run_pair(folder / "images" / a, folder / "images" / b, cal,
                                         options=opts)
                except TwoviewError as e:
                    c = last.get("c")
                    rows.append((k, np.nan, np.nan, np.nan, _kind(c), _secs(c),
                                 dict(pair=f"{a}-{b}", refused=str(e).splitlines()[0][:80])))
                    continue
                er = rotation_error_deg(r.motion.R, R)
                et = translation_error_deg(r.motion.T, T) if r.motion.T is not None else np.nan
                sd = r.errors.rotation_std_deg if r.errors is not None else np.nan
                st = r.errors.translation_direction_std_deg if r.errors is not None else np.nan
                x = r.crosscheck
                rows.append((k, er, et, er / sd, _kind(last["c"]), _secs(last["c"]),
                             dict(pair=f"{a}-{b}", std_r=sd, std_t=st, refused=None,
                                  degenerate=bool(r.degenerate),
                                  disagrees=None if x is None else bool(x.disagrees))))
    finally:
        pipemod.pair_correspondences = orig
    return rows


def _kind(c):
    g = getattr(c, "guidance", None)
    return "failed" if g is None else getattr(g, "kind", "?")


def _secs(c):
    return np.nan if c is None else sum(c.timing_s.values())


def peer_set(folder: Path, spacings):
    gt = load_ground_truth(folder / "cameras.json")
    names = sorted(gt)
    rows = []
    for k in spacings:
        for i in range(len(names) - k):
            a, b = names[i], names[i + k]
            R, T = relative_motion(gt, a, b)
            Rp, tp, sec = poselib_pose(folder / "images" / a, folder / "images" / b, gt[a][0])
            rows.append((k, rotation_error_deg(Rp, R), translation_error_deg(tp, T), np.nan,
                         "sift", np.nan))
    return rows


def report(set_name, label, rows, spacings):
    for k in spacings:
        e = [r for r in rows if r[0] == k]
        a = np.array([r[1:4] for r in e], float)
        ok = np.isfinite(a[:, 0])
        med = (f"{np.median(a[ok, 0]):.3f} | {np.median(a[ok, 1]):.3f} | {a[ok, 0].max():.3f} | "
               f"{a[ok, 1].max():.3f}") if ok.any() else "— | — | — | —"
        z = a[ok, 2]
        flag = "—" if np.isnan(z).all() else f"{int(np.sum(z > 3))}"
        kinds = ", ".join(f"{n} {c}" for n, c in Counter(r[4] for r in e).most_common())
        secs = np.array([r[5] for r in e], float)
        s = f"{np.nanmean(secs):.3f}" if np.isfinite(secs).any() else "—"
        print(f"| {set_name} | {label} | {k} | {ok.sum()}/{len(e)} | {med} | {flag} | {kinds} | {s} |")


def trust(set_name, rows, floors):
    """Issue 18's count on run_set's rows (cross-check on): wrong = R or T-hat error above
    3 x hypot(std, floor); flagged = refused (exit 3), degenerate or the check disagrees."""
    for k in sorted({r[0] for r in rows}):
        fr, ft = floors(k)
        n = wrong = flagged_wrong = false_flags = 0
        silent, alarms = [], []
        for r in (r for r in rows if r[0] == k):
            n += 1
            d = r[6]
            if d["refused"] is not None:
                wrong += 1                              # no motion: counted wrong, and refused
                flagged_wrong += 1
                continue
            big = (r[1] > 3 * np.hypot(d["std_r"], fr)
                   or (np.isfinite(r[2]) and r[2] > 3 * np.hypot(d["std_t"], ft)))
            flag = d["degenerate"] or bool(d["disagrees"])
            wrong += big
            flagged_wrong += big and flag
            false_flags += flag and not big
            if flag and not big:
                alarms.append(d["pair"])
            if big and not flag:
                silent.append(f"{d['pair']} R {r[1]:.3f}/{d['std_r']:.3f} T {r[2]:.3f}/"
                              f"{d['std_t']:.3f}")
        print(f"| {set_name} | {k} | {n} | {wrong} | {flagged_wrong} | {wrong - flagged_wrong} | "
              f"{false_flags} {' '.join(alarms)} | {'; '.join(silent) or '—'} |", flush=True)


def timing(folder: Path, pairs, repeats: int = 3, **kw):
    """Best of `repeats` seconds per correspondence sub-stage (grey images loaded once)."""
    import cv2
    from twoview_cli.correspondences import find_correspondences
    for a, b in pairs:
        g1, g2 = (cv2.cvtColor(cv2.imread(str(folder / "images" / n)), cv2.COLOR_BGR2GRAY)
                  for n in (a, b))
        ts = [find_correspondences(g1, g2, grid=(40, 30), max_side=1536, **kw).timing_s
              for _ in range(repeats)]
        best = {k: min(t[k] for t in ts) for k in ts[0]}
        print(f"| {folder.name} {a}-{b} | " + " | ".join(f"{k} {v:.3f}" for k, v in best.items())
              + f" | sum {min(sum(t.values()) for t in ts):.3f} |")


def main(configs=None, sets=None, data=None, peers="peers"):
    global DATA
    DATA = Path(data) if data else DATA
    set_names = list(SPACINGS) if sets in (None, "all") else sets.split(",")
    if configs == "timing":
        with tempfile.TemporaryDirectory() as tmp:
            for n, folder in build_sets(set_names, Path(tmp)).items():
                names = sorted(load_ground_truth(folder / "cameras.json"))
                timing(folder, [(names[0], names[1]), (names[3], names[5])])
        return
    if configs is not None and configs.split(":")[0] == "trust":
        from bench_crosscheck import GT_FLOOR_BY_SPACING_DEG
        extra = dict(kv.split("=") for kv in configs.split(":")[1:])   # trust:max_side=192
        opts = RunOptions(**{k: int(v) for k, v in extra.items()})
        print("| set | spacing | pairs | wrong (> 3 std) | of them flagged | **unflagged** | "
              "flagged, not wrong | unflagged pairs: error / std R, T-hat (deg) |")
        print("|---|---|---|---|---|---|---|---|")
        with tempfile.TemporaryDirectory() as tmp:
            for n, folder in build_sets(set_names, Path(tmp)).items():
                floors = ((lambda k: (0.0, 0.0)) if n.startswith("turntable")
                          else GT_FLOOR_BY_SPACING_DEG.__getitem__)
                trust(n, run_set(folder, SPACINGS[n], opts), floors)
        return
    chosen = list(CONFIGS) if configs in (None, "all") else [list(CONFIGS)[int(i)]
                                                              for i in configs.split(",")]
    print("| set | method | spacing | posed | median rot ° | median transl ° | max rot ° | "
          "max transl ° | rot > 3σ̂ | guidance | corr. s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        folders = build_sets(set_names, Path(tmp))
        for n, folder in folders.items():
            for label in chosen:
                cfg = dict(CONFIGS[label])
                corr = cfg.pop("_corr", {})
                opts = RunOptions(crosscheck=False, **cfg)
                report(n, label, run_set(folder, SPACINGS[n], opts, corr), SPACINGS[n])
            if peers != "nopeers":
                report(n, "PoseLib (full-size SIFT)", peer_set(folder, SPACINGS[n]), SPACINGS[n])


if __name__ == "__main__":
    main(*sys.argv[1:])

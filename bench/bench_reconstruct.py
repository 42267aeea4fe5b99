"""``twoview batch --reconstruct`` against COLMAP's own pipeline on one folder, side by side in
one run: pycolmap extract_features (SIFT) + match_exhaustive + incremental_mapping, the same
intrinsics, held fixed.  Each pipeline runs in a fresh process (imports included).

Usage: python bench/bench_reconstruct.py [DATA_DIR] [--jobs J] [--variants] [--keep DIR]
DATA_DIR holds images/ and cameras.json (default ../shared/data/fountain-P11); the calibration
is calib/fountain-P11.yaml.  --variants also runs --mapper incremental and --no-link.

Columns: images registered; camera-centre error after a similarity alignment to the ground
truth (max and mean, % of the camera spread = mean distance of the true centres from their
centroid); median relative-rotation error over all image pairs; whole wall time; and for
twoview the fraction of consecutive images' relative rotations within 2 sigma (3-dof chi^2,
95.45%) of the model's own covariance against the ground truth.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TWOVIEW = Path(sys.executable).with_name("twoview")
CALIB = ROOT / "calib" / "fountain-P11.yaml"


def colmap_pipeline(images: Path, work: Path) -> None:
    """COLMAP on the folder (this runs in its own process): SIFT, exhaustive matching,
    incremental mapping with the calibration's intrinsics fixed; writes work/sparse/0."""
    import pycolmap
    from twoview_cli.calibration import read_calibration
    from twoview_cli.reconstruction.folders import image_size
    first = sorted(images.glob("*.jpg"))[0]
    cal = read_calibration(CALIB).scaled_to(*image_size(first))
    K = cal.K
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    reader.camera_params = f"{K[0, 0]},{K[1, 1]},{K[0, 2] + 0.5},{K[1, 2] + 0.5}"
    db = work / "database.db"
    pycolmap.extract_features(db, images, camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader)
    pycolmap.match_exhaustive(db)
    opts = pycolmap.IncrementalPipelineOptions()
    opts.ba_refine_focal_length = opts.ba_refine_principal_point = False
    opts.ba_refine_extra_params = False
    opts.random_seed = 0
    models = pycolmap.incremental_mapping(db, images, work / "models", opts)
    best = max(models.values(), key=lambda r: r.num_reg_images())
    (work / "sparse" / "0").mkdir(parents=True)
    best.write(work / "sparse" / "0")


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode not in (0, 4):
        sys.exit(f"{cmd[0]} failed ({p.returncode}): {p.stderr[-2000:] or p.stdout[-2000:]}")
    return time.perf_counter() - t0


def score(model_dir: Path, gt, cameras_json: Path | None) -> dict:
    import pycolmap
    from twoview_cli.reconstruction.evaluate import model_poses, pose_errors
    rec = pycolmap.Reconstruction(str(model_dir))
    poses = model_poses(rec)
    e = pose_errors({n: poses[n] for n in sorted(poses)}, gt)
    row = {"registered": rec.num_reg_images(), "max_c": 100 * e.centre_error.max(),
           "mean_c": 100 * e.centre_error.mean(), "rot": float(np.median(e.relative_rotation_deg)),
           "cover": None}
    if cameras_json is not None:
        g = json.loads((cameras_json.parent / "model.json").read_text()).get("ground_truth") or {}
        row["cover"] = g.get("consecutive_within_2sigma")
    return row


def against_colmap(model: Path, colmap_sparse: Path) -> dict:
    """Our model's consecutive relative rotations against COLMAP's SIFT model of the same
    folder (an independent measurement, no ground truth): 3-dof chi^2 under our model's own
    covariance (re-estimated from sparse/0 as --reconstruct does, with the median correlation
    inflation of the pairs' report.json beside it; COLMAP's own error left out, so strict).  -> {"within_2sigma", "mahalanobis", "difference_deg"}."""
    import pycolmap
    from twoview_cli.metrics import rotation_error_deg
    from twoview_cli.reconstruction.covariance import model_covariance
    from twoview_cli.reconstruction.engine import quiet_colmap
    from twoview_cli.reconstruction.evaluate import (model_poses, relative_pose_mahalanobis2,
                                                     within_2sigma_3dof)
    ours, theirs = pycolmap.Reconstruction(str(model)), pycolmap.Reconstruction(str(colmap_sparse))
    reports = Path(model).parents[2].glob("*/report.json")
    infl = [json.loads(r.read_text())["estimated_errors"]["correlation_inflation"] for r in reports]
    with quiet_colmap():
        cov = model_covariance(ours, float(np.median(infl)) if infl else 1.0)
    P, Q = model_poses(ours), model_poses(theirs)
    ids = {ours.image(i).name: i for i in ours.reg_image_ids()}
    names = sorted(n for n in P if n in Q)
    d2, diff = [], []
    for a, b in zip(names, names[1:]):
        ref = Q[b][0] @ Q[a][0].T
        c = cov.relative(ours, ids[a], ids[b])[:3, :3]
        d2.append(relative_pose_mahalanobis2(P[a][0], P[b][0], ref, c))
        diff.append(rotation_error_deg(P[b][0] @ P[a][0].T, ref))
    return {"within_2sigma": within_2sigma_3dof(d2), "mahalanobis": np.sqrt(d2).round(2).tolist(),
            "difference_deg": np.round(diff, 4).tolist()}


def against_ground_truth(model: Path, cameras_json: Path, floor_deg: float) -> dict:
    """Our model's consecutive relative rotations against the ground truth, 3-dof chi^2 under
    the model's covariance (as in against_colmap) plus the ground truth's own error per relative
    rotation (floor_deg, isotropic: bench_gt_floor.py measures its RMS angle, so floor_deg**2 / 3
    per axis), and without it.  -> {"within_2sigma", "within_2sigma_raw", "mahalanobis"}."""
    import pycolmap
    from twoview_cli.ground_truth import load_ground_truth
    from twoview_cli.reconstruction.covariance import model_covariance
    from twoview_cli.reconstruction.engine import quiet_colmap
    from twoview_cli.reconstruction.evaluate import (model_poses, relative_pose_mahalanobis2,
                                                     within_2sigma_3dof)
    gt = load_ground_truth(cameras_json)
    ours = pycolmap.Reconstruction(str(model))
    reports = Path(model).parents[2].glob("*/report.json")
    infl = [json.loads(r.read_text())["estimated_errors"]["correlation_inflation"] for r in reports]
    with quiet_colmap():
        cov = model_covariance(ours, float(np.median(infl)) if infl else 1.0)
    P = model_poses(ours)
    ids = {ours.image(i).name: i for i in ours.reg_image_ids()}
    names = sorted(n for n in P if n in gt)
    g = np.radians(floor_deg) ** 2 / 3 * np.eye(3)
    d2, raw = [], []
    for a, b in zip(names, names[1:]):
        ref = gt[b][1] @ gt[a][1].T
        c = cov.relative(ours, ids[a], ids[b])[:3, :3]
        d2.append(relative_pose_mahalanobis2(P[a][0], P[b][0], ref, c + g))
        raw.append(relative_pose_mahalanobis2(P[a][0], P[b][0], ref, c))
    return {"within_2sigma": within_2sigma_3dof(d2), "within_2sigma_raw": within_2sigma_3dof(raw),
            "mahalanobis": np.sqrt(d2).round(2).tolist(), "floor_deg": floor_deg}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?", default=ROOT.parent / "shared" / "data" / "fountain-P11", type=Path)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--variants", action="store_true")
    ap.add_argument("--keep", type=Path, help="keep every pipeline's output folder here")
    ap.add_argument("--colmap-into", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--against-colmap", nargs=2, type=Path, metavar=("OURS", "COLMAP"),
                    help="only compare two kept models (OURS/sparse/0, COLMAP/sparse/0)")
    ap.add_argument("--against-gt", type=Path, metavar="OURS",
                    help="only score a kept model (OURS/sparse/0) against DATA_DIR's ground "
                         "truth with its own error (bench_fountain.GT_FLOOR_DEG) in quadrature")
    a = ap.parse_args()
    if a.against_gt:
        from bench_fountain import GT_FLOOR_DEG
        return print(json.dumps(against_ground_truth(a.against_gt, a.data / "cameras.json",
                                                     GT_FLOOR_DEG[0])))
    if a.against_colmap:
        return print(json.dumps(against_colmap(*a.against_colmap)))
    images = a.data / "images"
    if a.colmap_into:
        return colmap_pipeline(images, a.colmap_into)
    from twoview_cli.ground_truth import load_ground_truth
    gt = load_ground_truth(a.data / "cameras.json")
    runs = [("twoview --reconstruct (global, linked)", [])]
    if a.variants:
        runs += [("twoview --reconstruct --mapper incremental", ["--mapper", "incremental"]),
                 ("twoview --reconstruct --no-link", ["--no-link"])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if a.keep:
            tmp = a.keep
            Path(tmp).mkdir(parents=True, exist_ok=False)
        for k, (name, extra) in enumerate(runs):
            out = Path(tmp) / f"tv{k}"
            wall = timed([str(TWOVIEW), "batch", str(images), "--calib", str(CALIB), "-o", str(out),
                          "--reconstruct", "-q", "--jobs", str(a.jobs), "--ground-truth",
                          str(a.data / "cameras.json"), *extra])
            model = out / images.resolve().name / "reconstruction"
            rows.append((name, wall, score(model / "sparse" / "0", gt, model / "cameras.json")))
        work = Path(tmp) / "colmap"
        work.mkdir()
        wall = timed([sys.executable, __file__, str(a.data), "--colmap-into", str(work)])
        rows.append(("COLMAP SIFT + exhaustive + incremental", wall, score(work / "sparse" / "0", gt, None)))
    n = len(list(images.glob("*.jpg")))
    print("| pipeline | registered | centre error max / mean (% spread) | median rel. rotation ° "
          "| wall s | consecutive within 2σ |\n|---|---|---|---|---|---|")
    for name, wall, r in rows:
        cover = "n/a" if r["cover"] is None else f"{r['cover']:.0%}"
        print(f"| {name} | {r['registered']}/{n} | {r['max_c']:.3f} / {r['mean_c']:.3f} | "
              f"{r['rot']:.4f} | {wall:.1f} | {cover} |")


if __name__ == "__main__":
    main()

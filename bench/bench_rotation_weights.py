"""Information-weighted rotation averaging against COLMAP's (GLOMAP's) unweighted one, in the
same run, on the pairs of a ``twoview batch --reconstruct`` output folder.

Usage: python bench/bench_rotation_weights.py OUT/<folder> IMAGES CAMERAS_JSON

The model is first built as --reconstruct does (GLOMAP's global mapper).  Then on copies of it,
pycolmap's rotation averaging (run_rotation_averaging, INLIER_MATCH_COUNT reweighting) is run on
a pose graph of our pairs' rotations, once with every edge weighted alike and once with each
edge weighted by its pair's rotation information 3 / trace(cov_omega) (a scalar: GLOMAP's
weights are scalars, so the information matrix enters through its mean eigenvalue), followed by
pycolmap's global positioning and bundle adjustment.  Printed: the relative-rotation errors
against the ground truth after the averaging alone and after positioning + adjustment.
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    import tempfile
    import pycolmap
    from twoview_cli.calibration import read_calibration
    from twoview_cli.ground_truth import load_ground_truth
    from twoview_cli.reconstruction.engine import quiet_colmap, run_mapper, write_database
    from twoview_cli.reconstruction.evaluate import model_poses, pose_errors
    from twoview_cli.reconstruction.folders import image_size
    from twoview_cli.reconstruction.matches import MATCHES_FILE, PairMatches
    from twoview_cli.reconstruction.tracks import build_keypoints
    folder, images, gt_path = map(Path, sys.argv[1:4])
    pairs = [PairMatches.read(p) for p in sorted(folder.glob(f"*/{MATCHES_FILE}"))]
    names = sorted({n for p in pairs for n in (p.image1, p.image2)})
    cal = read_calibration(ROOT / "calib" / "fountain-P11.yaml").scaled_to(*image_size(images / names[0]))
    gt = load_ground_truth(gt_path)
    with tempfile.TemporaryDirectory() as d, quiet_colmap():
        ids = write_database(Path(d) / "db.db", names, cal, build_keypoints(pairs), pairs)
        rec = run_mapper("global", Path(d) / "db.db", images, d, 0, -1)[0]
    print(f"{len(pairs)} pairs, {len(names)} images")
    print("| rotation averaging | relative rotation after averaging: median / max ° | "
          "after positioning + BA: median / max ° |\n|---|---|---|")
    for weighted in (False, True):
        r = pycolmap.Reconstruction(rec)
        pg = pycolmap.PoseGraph()
        info = [3.0 / np.trace(p.cov_omega) for p in pairs]
        for p, w in zip(pairs, info):
            e = pycolmap.PoseGraphEdge(pycolmap.Rigid3d(np.hstack([p.R, p.T.reshape(3, 1)])))
            e.num_matches = int(round(1000 * w / max(info))) if weighted else 1000
            pg.add_edge(ids[p.image1], ids[p.image2], e)
        o = pycolmap.RotationEstimatorOptions()
        o.reweighting = pycolmap.RotationAveragingReweighting.INLIER_MATCH_COUNT
        o.random_seed = 0
        with quiet_colmap():
            pycolmap.run_rotation_averaging(o, pg, r, [])
        with np.errstate(invalid="ignore", divide="ignore"):    # centres all zero here
            ra = pose_errors({n: (R, np.zeros(3)) for n, (R, _) in model_poses(r).items()}, gt)
        with quiet_colmap():
            gp = pycolmap.GlobalPositionerOptions()
            gp.random_seed = 0
            pycolmap.run_global_positioning(gp, pg, r)
            ba = pycolmap.BundleAdjustmentOptions()
            ba.refine_focal_length = ba.refine_principal_point = ba.refine_extra_params = False
            ba.print_summary = False
            pycolmap.bundle_adjustment(r, ba)
        fin = pose_errors(model_poses(r), gt)
        name = "information-weighted (3 / tr cov_omega)" if weighted else "unweighted (COLMAP's)"
        print(f"| {name} | {np.median(ra.relative_rotation_deg):.4f} / {ra.relative_rotation_deg.max():.4f} "
              f"| {np.median(fin.relative_rotation_deg):.4f} / {fin.relative_rotation_deg.max():.4f} |")


if __name__ == "__main__":
    main()

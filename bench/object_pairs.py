"""Object-centric pairs with exact ground truth, for bench/bench_objects.py (not tests).

- fountain-P11 masked to the sculpture on black: one world-space box round the fountain
  (fixed corners below: the 4-96 % extent, along its principal axes, of the SIFT points of
  0005-0006 (8000 features, ratio 0.7) triangulated with the ground-truth cameras inside
  x in (330, 1080), y < 930 of 0005, all
  reprojecting within 1 px), projected into every view; outside the box's convex image
  outline the picture is set to black.  The same 3-D region in every view: a consistent mask.
- turntable renders (twoview_cli/correspondences/synthetic_turntable.py): a box and a
  24-sided "cylinder" textured with fountain crops, 25 degrees apart, black background.

Each set is written as images plus a cameras.json in fountain-P11's format, so run_pair,
twoview batch and the peers read them as they read fountain."""

import json
from pathlib import Path

import cv2
import numpy as np

from twoview_cli.correspondences.synthetic_turntable import turntable_views
from twoview_cli.ground_truth import load_ground_truth

#: World-space corners of the box round fountain-P11's sculpture (see the module docstring).
FOUNTAIN_BOX = np.array([
    [-14.7527, -10.148, 2.0617], [-14.3567, -8.9298, 1.1535], [-18.8514, -9.2534, 1.4747],
    [-18.4555, -8.0352, 0.5664], [-14.8271, -13.1753, -2.0314], [-14.4312, -11.9571, -2.9397],
    [-18.9259, -12.2807, -2.6185], [-18.5299, -11.0625, -3.5267]])
#: Turntable camera: fountain-like focal length at 1536 x 1024.
TURNTABLE_K = np.array([[1400.0, 0, 767.5], [0, 1400.0, 511.5], [0, 0, 1]])
TURNTABLE_STEP_DEG = 25.0


def _write(out: Path, names, images, Ks, Rs, ts):
    (out / "images").mkdir(parents=True, exist_ok=True)
    cams = []
    for n, img, K, R, t in zip(names, images, Ks, Rs, ts):
        cv2.imwrite(str(out / "images" / n), img)
        cams.append({"image": n, "width": img.shape[1], "height": img.shape[0],
                     "K": K.tolist(), "R": R.tolist(), "t": t.tolist()})
    (out / "cameras.json").write_text(json.dumps({"cameras": cams}, indent=1))
    return out


def masked_fountain(data: Path, out: Path) -> Path:
    """fountain-P11 (data) masked to FOUNTAIN_BOX's outline in every view -> out (PNG)."""
    gt = load_ground_truth(data / "cameras.json")
    names, images, Ks, Rs, ts = [], [], [], [], []
    for n, (K, R, t) in sorted(gt.items()):
        img = cv2.imread(str(data / "images" / n), cv2.IMREAD_COLOR)
        q = (FOUNTAIN_BOX @ R.T + t) @ K.T
        hull = cv2.convexHull(np.float32(q[:, :2] / q[:, 2:]))
        mask = cv2.fillConvexPoly(np.zeros(img.shape[:2], np.uint8), np.int32(np.round(hull)), 1)
        names.append(Path(n).stem + ".png")
        images.append(img * mask[..., None])
        Ks.append(K), Rs.append(R), ts.append(t)
    return _write(out, names, images, Ks, Rs, ts)


def _crops(data: Path):
    im = [cv2.imread(str(data / "images" / f"{i:04d}.jpg"), cv2.IMREAD_GRAYSCALE)
          for i in (0, 3, 7, 10)]
    box = [im[0][300:800, 100:600], im[1][200:700, 600:1100], im[2][100:600, 200:700],
           im[3][400:900, 900:1400], im[1][500:1000, 0:500]]
    strip = cv2.resize(im[0][200:900, :], (2400, 700), interpolation=cv2.INTER_AREA)
    return {"box": (box, 4, 0.5), "cylinder": ([strip, box[4]], 24, 0.45)}


def turntable(data: Path, out: Path, kind: str, n_views: int = 8) -> Path:
    """n_views turntable renders of `kind` ("box" or "cylinder") -> out (PNG, cameras.json)."""
    textures, sides, radius = _crops(data)[kind]
    views = turntable_views(textures, TURNTABLE_K, (1536, 1024), TURNTABLE_STEP_DEG, n_views,
                            sides=sides, radius=radius, seed={"box": 1, "cylinder": 2}[kind])
    return _write(out, [f"{i:04d}.png" for i in range(n_views)], [v.image for v in views],
                  [TURNTABLE_K] * n_views, [v.R for v in views], [v.t for v in views])


def build_all(data: Path, root: Path) -> dict[str, Path]:
    """Every object-centric set under root: {name: folder}."""
    return {"fountain-masked": masked_fountain(data, root / "fountain-masked"),
            "turntable-box": turntable(data, root / "turntable-box", "box"),
            "turntable-cylinder": turntable(data, root / "turntable-cylinder", "cylinder")}


if __name__ == "__main__":
    import sys
    print(build_all(Path(sys.argv[1]), Path(sys.argv[2])))

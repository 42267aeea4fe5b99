"""The files of one folder's model, built in memory and written as one set into
``OUT/<folder>/reconstruction/`` (batch.commit.commit_pair's staging folder and rename):

- ``sparse/0/`` (``sparse/1/``, ... when COLMAP split the folder): COLMAP binary and text;
- ``points.ply``: every model's 3-D points in their colours, camera centres in red;
- ``cameras.json``: each image's ``cam_from_world`` (R, t), centre and covariance;
- ``model.json``: the FolderModel (what went in, what came out, track lengths, timing).
"""

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..export import ply_bytes
from ..fileio import write_bytes_atomic
from ..motion.linalg import skew
from .covariance import ModelCovariance

if TYPE_CHECKING:
    import pycolmap

CAMERAS_SCHEMA = "twoview.cameras/1"
CAMERA_COLOUR = (255, 0, 0)


def centre_covariance(R: np.ndarray, t: np.ndarray, cov6: np.ndarray) -> np.ndarray:
    """(3, 3) covariance of the centre c = -R^T t for cov6 (6, 6) of [omega, dt] with
    R = exp([omega]_x) R_hat (Ceres' quaternion manifold, as COLMAP):
    dc = -R^T [t]_x omega - R^T dt."""
    J = np.hstack([-R.T @ skew(t), -R.T])
    return J @ cov6 @ J.T


def cameras_json(models: Sequence["pycolmap.Reconstruction"], names: Sequence[str],
                 covs: Sequence[ModelCovariance | None]) -> dict:
    """cameras.json: one entry per image of the folder (registered or not), world to camera
    ``x_cam = R x_world + t``, K in OpenCV pixels (COLMAP's principal point - 0.5)."""
    cams = {}
    for k, (rec, cov) in enumerate(zip(models, covs)):
        for iid in rec.reg_image_ids():
            im = rec.image(iid)
            M = np.asarray(im.cam_from_world().matrix(), float)
            R, t = M[:, :3], M[:, 3]
            f = im.camera.params
            K = [[f[0], 0.0, f[2] - 0.5], [0.0, f[1], f[3] - 0.5], [0.0, 0.0, 1.0]]
            entry = {"image": im.name, "registered": True, "model": k, "width": im.camera.width,
                     "height": im.camera.height, "K": K, "R": R.tolist(), "t": t.tolist(),
                     "centre": (-R.T @ t).tolist(), "covariance": None}
            c6 = None if cov is None else cov.cov.get(iid)
            if c6 is not None:
                cc = centre_covariance(R, t, c6)
                entry.update(covariance=c6.tolist(), centre_covariance=cc.tolist(),
                             rotation_std_deg=float(np.degrees(np.sqrt(np.trace(c6[:3, :3])))),
                             centre_std=float(np.sqrt(np.trace(cc))))
            ref = min(rec.reg_image_ids(), key=lambda i: rec.image(i).name)
            c_ref = None if cov is None or iid == ref else cov.relative6(rec, ref, iid)
            if c_ref is not None:
                entry["relative_to_first"] = {
                    "image": rec.image(ref).name, "covariance": c_ref.tolist(),
                    "rotation_std_deg": float(np.degrees(np.sqrt(np.trace(c_ref[:3, :3]))))}
            cams[im.name] = entry
    return {"schema": CAMERAS_SCHEMA,
            "convention": "world to camera x_cam = R @ x_world + t (COLMAP cam_from_world); "
                          "covariance (6, 6) of [omega, dt], R = exp([omega]_x) R_hat, rotation "
                          "in rad, t in model units, times inflation * sigma^2 (model.json), in "
                          "the frame COLMAP's three-point gauge fixes (frame-dependent: large "
                          "when the three points are close); relative_to_first: the covariance "
                          "of cam_from_first (the first image of the model by name), which "
                          "does not depend on the model's frame; "
                          "K in OpenCV pixels (origin at the centre of the top-left pixel)",
            "cameras": [cams.get(n, {"image": n, "registered": False}) for n in names]}


def cloud_bytes(models: Sequence["pycolmap.Reconstruction"]) -> bytes:
    """points.ply: the 3-D points of every model (their colours) and the camera centres (red)."""
    pts, col = [], []
    for rec in models:
        for p in rec.points3D.values():
            pts.append(p.xyz)
            col.append(p.color)
        for iid in rec.reg_image_ids():
            pts.append(rec.image(iid).projection_center())
            col.append(CAMERA_COLOUR)
    P = np.asarray(pts, float).reshape(-1, 3)
    return ply_bytes(P, np.asarray(col, np.uint8).reshape(-1, 3))


def write_model_files(stage: Path, models: Sequence["pycolmap.Reconstruction"],
                      cameras: dict, summary: dict) -> None:
    """Write every file of the set into ``stage`` (a fresh staging folder)."""
    from ..colmap import write_reconstruction
    for k, rec in enumerate(models):
        write_reconstruction(rec, stage / "sparse" / str(k))
    write_bytes_atomic(stage / "points.ply", cloud_bytes(models))
    write_bytes_atomic(stage / "cameras.json", json.dumps(cameras, indent=1, allow_nan=False) + "\n")
    write_bytes_atomic(stage / "model.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")

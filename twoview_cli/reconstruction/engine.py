"""The adapter to COLMAP's SfM engine (pycolmap): our keypoints, matches and two-view
geometries into a ``pycolmap.Database``, then pycolmap's incremental mapper or GLOMAP's global
mapper builds the model with the intrinsics held fixed.  No mapper or bundle adjuster of ours.

Pixels: COLMAP's origin is the corner of the top-left pixel, OpenCV's its centre: keypoints
are written +0.5 (and colmap.colmap_camera_from_calibration shifts the principal point).
"""

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..calibration import Calibration
from ..colmap import colmap_camera_from_calibration
from ..errors import EstimationError
from ..motion.linalg import skew
from .matches import PairMatches
from .tracks import Keypoints

if TYPE_CHECKING:
    import pycolmap

MAPPERS = ("incremental", "global")


@contextmanager
def quiet_colmap() -> Iterator[None]:
    """COLMAP's log (glog, stderr) off inside the block but for fatal messages: the library is
    silent, and a mapper that fails (GLOMAP logs "Global mapping failed" at ERROR level) ends
    in an empty result or an exception, which twoview reports in a line of its own."""
    import pycolmap
    level = pycolmap.logging.minloglevel
    pycolmap.logging.minloglevel = 3
    try:
        yield
    finally:
        pycolmap.logging.minloglevel = level


def write_database(path: str | Path, names: Sequence[str], calib: Calibration, kp: Keypoints,
                   pairs: Sequence[PairMatches]) -> dict[str, int]:
    """A COLMAP database at ``path`` (a new file): one camera (the folder's calibration), one
    image (its own trivial rig and frame) per name, its keypoints, and per pair the raw matches
    and a CALIBRATED two-view geometry: E = [T]_x R, cam2_from_cam1 = (R, T), the inlier
    matches.  -> {image name: image_id}."""
    import pycolmap
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(colmap_camera_from_calibration(calib, 1))
    ids = {}
    for k, name in enumerate(names, start=1):
        rec.add_image_with_trivial_frame(pycolmap.Image(name=name, camera_id=1, image_id=k))
        ids[name] = k
    with pycolmap.Database.open(str(path)) as db:
        for cam in rec.cameras.values():
            db.write_camera(cam, use_camera_id=True)
        for rig in rec.rigs.values():
            db.write_rig(rig, use_rig_id=True)
        for frame in rec.frames.values():
            db.write_frame(frame, use_frame_id=True)
        for image in rec.images.values():
            db.write_image(image, use_image_id=True)
        for name in names:
            x = kp.keypoints.get(name, np.zeros((0, 2)))
            db.write_keypoints(ids[name], np.ascontiguousarray(x + 0.5, np.float32))
        for p in pairs:
            m = np.ascontiguousarray(kp.matches[(p.image1, p.image2)], np.uint32)
            db.write_matches(ids[p.image1], ids[p.image2], m)
            db.write_two_view_geometry(ids[p.image1], ids[p.image2], _geometry(p, m))
    return ids


def _geometry(p: PairMatches, inliers: np.ndarray) -> "pycolmap.TwoViewGeometry":
    import pycolmap
    g = pycolmap.TwoViewGeometry()
    g.config = pycolmap.TwoViewGeometryConfiguration.CALIBRATED
    g.E = skew(p.T) @ p.R
    g.cam2_from_cam1 = pycolmap.Rigid3d(np.hstack([p.R, p.T.reshape(3, 1)]))
    g.inlier_matches = inliers
    return g


def run_mapper(mapper: str, database: str | Path, image_dir: str | Path, work_dir: str | Path,
               seed: int = 0, threads: int = -1) -> list["pycolmap.Reconstruction"]:
    """pycolmap's incremental mapper or GLOMAP's global mapper on ``database``, intrinsics
    fixed.  -> the models, largest first (COLMAP may split a folder into several).
    Raises EstimationError when no model comes out."""
    import pycolmap
    if mapper == "incremental":
        opts = pycolmap.IncrementalPipelineOptions()
        opts.ba_refine_focal_length = False
        opts.ba_refine_principal_point = False
        opts.ba_refine_extra_params = False
        opts.mapper.abs_pose_refine_focal_length = False
        opts.mapper.abs_pose_refine_extra_params = False
        opts.min_model_size = 2
        opts.random_seed, opts.num_threads = seed, threads
        models = pycolmap.incremental_mapping(str(database), str(image_dir), str(work_dir), opts)
    elif mapper == "global":
        opts = pycolmap.GlobalPipelineOptions()
        ba = opts.mapper.bundle_adjustment
        ba.refine_focal_length = False
        ba.refine_principal_point = False
        ba.refine_extra_params = False
        opts.min_model_size = 2
        opts.random_seed, opts.num_threads = seed, threads
        models = pycolmap.global_mapping(str(database), str(image_dir), str(work_dir), opts)
    else:
        raise EstimationError(f"mapper must be one of {MAPPERS}, got {mapper!r}")
    out = sorted(models.values(), key=lambda r: -r.num_reg_images())
    if not out:
        raise EstimationError("COLMAP's mapper built no model from the pairs: too few pairs "
                              "passed, or their tracks do not connect the images")
    return out

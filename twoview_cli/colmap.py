"""The COLMAP model export: the pair as a COLMAP model (cameras, images, 3-D points and their
observations) written with COLMAP's own writers, and the COLMAP camera of a calibration (which
the cross-check's adapter, crosscheck/colmap_pose.py, uses too)."""

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .calibration import Calibration
from .errors import InputError

if TYPE_CHECKING:  # pycolmap is imported where it is used
    import pycolmap


def colmap_camera_from_calibration(cal: Calibration, camera_id: int) -> "pycolmap.Camera":
    """The COLMAP camera of a calibration, for the original (distorted) image.

    PINHOLE (fx, fy, cx, cy) without distortion; OPENCV (+ k1, k2, p1, p2) when OpenCV's k3..k6
    are zero; FULL_OPENCV (+ k3, k4, k5, k6) otherwise; OPENCV_FISHEYE (+ k1..k4) for the
    fisheye model: COLMAP's models use OpenCV's equations and order.  cx, cy + 0.5: COLMAP's pixel origin is the corner of the top-left pixel.
    Raises InputError for what COLMAP cannot represent (skew, thin-prism or tilt terms).
    """
    import pycolmap
    K = cal.K
    if abs(K[0, 1]) > 1e-12 * abs(K[0, 0]):
        raise InputError("the calibration has skew (K[0, 1] != 0), which COLMAP's cameras "
                         "cannot represent; drop --colmap")
    d = np.zeros(14)
    d[: cal.dist.size] = cal.dist
    if np.any(d[8:]):
        raise InputError("the calibration has thin-prism or tilt distortion terms (OpenCV's "
                         "s1..s4, tau), which COLMAP's cameras cannot represent; drop --colmap")
    base = [K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5]
    if cal.model == "fisheye":
        model, params = "OPENCV_FISHEYE", base + list(d[:4])
    elif not np.any(d):
        model, params = "PINHOLE", base
    elif not np.any(d[4:8]):
        model, params = "OPENCV", base + list(d[:4])
    else:
        model, params = "FULL_OPENCV", base + list(d[:8])
    return pycolmap.Camera(model=model, width=int(cal.width), height=int(cal.height),
                           params=np.asarray(params, float), camera_id=int(camera_id))


def colmap_image_names(image1: str | Path, image2: str | Path) -> tuple[Path, str, str]:
    """-> (image_path, name1, name2): the images' nearest common folder and their paths
    relative to it, as COLMAP's image_path and image names (``0004.jpg`` for a pair in one
    folder).  Raises InputError when both name the same file."""
    p1, p2 = Path(image1).resolve(), Path(image2).resolve()
    if p1 == p2:
        raise InputError(f"{image1} and {image2} are the same file; a COLMAP model needs two images")
    root = Path(os.path.commonpath([p1.parent, p2.parent]))
    return root, p1.relative_to(root).as_posix(), p2.relative_to(root).as_posix()


def build_reconstruction(names: tuple[str, str], calibs: tuple[Calibration, Calibration],
                         R: np.ndarray, T: np.ndarray, points1: np.ndarray, x1_px: np.ndarray,
                         x2_px: np.ndarray, colours: np.ndarray) -> "pycolmap.Reconstruction":
    """A ``pycolmap.Reconstruction`` of the pair: two cameras (each its own trivial rig), two
    registered images, and one 3-D point per correspondence observed in both.

    Camera 1 is the world frame: image 1's ``cam_from_world`` is the identity, image 2's is
    ``cam2_from_cam1`` = (R (3, 3), T (3,)), ``x2 = R x1 + T``.  points1 (M, 3): world points
    (camera-1 coordinates, baseline 1); x1_px, x2_px (M, 2): their observations in the original
    images' pixels, OpenCV convention (COLMAP's is +0.5); colours (M, 3) uint8.  Point errors
    are COLMAP's own mean reprojection errors (pixels, through the distortion model).
    """
    import pycolmap
    rec = pycolmap.Reconstruction()
    poses = (pycolmap.Rigid3d(), pycolmap.Rigid3d(np.hstack([R, np.reshape(T, (3, 1))])))
    for i, (name, cal, x, pose) in enumerate(zip(names, calibs, (x1_px, x2_px), poses), start=1):
        rec.add_camera_with_trivial_rig(colmap_camera_from_calibration(cal, i))
        keypoints = np.ascontiguousarray(np.asarray(x, float).reshape(-1, 2) + 0.5)
        rec.add_image_with_trivial_frame(pycolmap.Image(name=name, keypoints=keypoints, camera_id=i,
                                                        image_id=i), pose)
    pts, col = np.asarray(points1, float).reshape(-1, 3), np.asarray(colours, np.uint8).reshape(-1, 3)
    for j in range(len(pts)):
        track = pycolmap.Track([pycolmap.TrackElement(1, j), pycolmap.TrackElement(2, j)])
        rec.add_point3D(pts[j], track, col[j])
    rec.update_point_3d_errors()
    return rec


def write_reconstruction(rec: "pycolmap.Reconstruction", folder: str | Path) -> None:
    """Write ``rec`` into ``folder`` with COLMAP's own writers, binary (cameras.bin, images.bin,
    points3D.bin, rigs.bin, frames.bin) and text (the same as .txt): COLMAP reads the binary
    files when present, nerfstudio the text ones."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rec.write_binary(str(folder))
    rec.write_text(str(folder))

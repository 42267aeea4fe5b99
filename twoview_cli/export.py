"""Output files: the coloured PLY point cloud (the only Open3D importer) and the flow overlay.
Every file is written to a temporary name and renamed (fileio.atomic_path)."""

from pathlib import Path

import numpy as np

from .fileio import atomic_path


def write_ply(path: str | Path, points: np.ndarray, colours: np.ndarray,
              camera_centres: np.ndarray | None = None) -> int:
    """Binary little-endian PLY with ``red green blue`` uchar colours, written with Open3D.

    points (N, 3) float; colours (N, 3) uint8 RGB; camera_centres: optional (M, 3) appended as
    points coloured red (camera 1) and green (camera 2).  Returns the number of vertices.
    """
    import open3d as o3d
    pts, col = np.asarray(points, float), np.asarray(colours, float) / 255.0
    if camera_centres is not None:
        cc = np.asarray(camera_centres, float)
        pts = np.vstack([pts, cc])
        marks = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])[: len(cc)]
        col = np.vstack([col, marks])
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(pts)
    pc.colors = o3d.utility.Vector3dVector(col)
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), pc, write_ascii=False, compressed=False):
            raise OSError(f"Open3D could not write {path}")
    return len(pts)


def write_flow_overlay(path: str | Path, picture_rgb: np.ndarray, scale: float, x1_px: np.ndarray,
                       x2_px: np.ndarray, inliers: np.ndarray) -> None:
    """Sampled displacement vectors over image 1 (like Fig. 17c): inliers green, rejected red.

    picture_rgb (h, w, 3) uint8: image 1 resized by ``scale``; x1_px, x2_px (N, 2) in image 1's
    pixels; inliers (N,) bool.
    """
    import cv2
    img = (0.6 * picture_rgb[:, :, ::-1]).astype(np.uint8)
    ok = np.isfinite(x2_px).all(1)
    for a, b, good in zip(x1_px[ok] * scale, x2_px[ok] * scale, inliers[ok]):
        colour = (60, 220, 60) if good else (40, 40, 230)
        cv2.arrowedLine(img, tuple(int(round(v)) for v in a), tuple(int(round(v)) for v in b),
                        colour, 1, cv2.LINE_AA, tipLength=0.25)
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), img, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
            raise OSError(f"OpenCV could not write {path}")

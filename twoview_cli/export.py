"""Output pictures and point clouds: the coloured PLY (the only Open3D importer) and flow.png.

The PLY is built with numpy in exactly the layout Open3D writes (binary little-endian, double
x y z [nx ny nz], uchar red green blue), so MeshLab and CloudCompare open it as before, and
Open3D's 0.7 s import stays off the default path.  Open3D is used for what only it does here:
statistical outlier removal and normal estimation (CloudOptions), both optional.  (Importing
it on a background thread while the flow runs was measured and gave nothing on 2 cores: the
import competes with the flow; bench/README.md.)
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError, OutputError
from .fileio import write_bytes_atomic

#: Okabe & Ito's colour-blind-safe palette, RGB.
OKABE_ITO = {"sky_blue": (86, 180, 233), "orange": (230, 159, 0), "reddish_purple": (204, 121, 167),
             "yellow": (240, 228, 66), "bluish_green": (0, 158, 115), "vermillion": (213, 94, 0)}

#: Sample classes of flow.png, drawn in this order (used last, on top): label, colour.
CLASSES = {"out_of_image": ("rejected: target outside image 2", "yellow"),
           "forward_backward": ("rejected: forward-backward", "reddish_purple"),
           "silhouette": ("rejected: on a silhouette", "bluish_green"),
           "robust_outlier": ("rejected: robust outlier", "orange"),
           "off_homography": ("rejected: off the plane's homography", "vermillion"),
           "used": ("used", "sky_blue")}
#: A numpy dtype that holds every class name.
CLASS_DTYPE = f"<U{max(map(len, CLASSES))}"


@dataclass(frozen=True)
class CloudOptions:
    """What the point cloud export does beyond writing the points (both need Open3D).

    remove_outliers: drop Open3D's statistical outliers (points whose mean distance to their
    ``outlier_neighbours`` nearest neighbours exceeds the mean of that distance by
    ``outlier_std_ratio`` std).  normals: estimate normals from ``normal_neighbours`` neighbours
    (PCA), oriented towards camera 1, written as nx ny nz (MeshLab/CloudCompare shade by them).
    """

    remove_outliers: bool = False
    outlier_neighbours: int = 20
    outlier_std_ratio: float = 2.0
    normals: bool = False
    normal_neighbours: int = 30

    def to_dict(self) -> dict:
        return {"remove_outliers": self.remove_outliers, "outlier_neighbours": self.outlier_neighbours,
                "outlier_std_ratio": self.outlier_std_ratio, "normals": self.normals,
                "normal_neighbours": self.normal_neighbours}


@dataclass(frozen=True)
class Cloud:
    """The exported points: keep (M,) bool over the input points; points (K, 3), colours (K, 3)
    uint8 and normals (K, 3) or None of the kept ones; outliers: how many were removed."""

    keep: np.ndarray
    points: np.ndarray
    colours: np.ndarray
    normals: np.ndarray | None
    outliers: int


def prepare_cloud(points: np.ndarray, colours: np.ndarray,
                  options: CloudOptions = CloudOptions()) -> Cloud:
    """Apply the optional Open3D steps of ``options`` to points (M, 3) with colours (M, 3) uint8.

    Raises OutputError when Open3D is needed and cannot be imported.
    """
    pts = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
    col = np.ascontiguousarray(colours, np.uint8).reshape(-1, 3)
    keep = np.ones(len(pts), bool)
    normals = None
    if options.remove_outliers or options.normals:
        try:
            import open3d as o3d
        except ImportError as e:
            raise OutputError(f"Open3D could not be imported ({e}): install open3d-cpu, or drop "
                              "--remove-outliers and --normals") from e
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        if options.remove_outliers and len(pts) > options.outlier_neighbours:
            _, idx = pc.remove_statistical_outlier(int(options.outlier_neighbours),
                                                   float(options.outlier_std_ratio))
            keep[:] = False
            keep[np.asarray(idx, int)] = True
            pc = pc.select_by_index(np.flatnonzero(keep).tolist())
        if options.normals:
            pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(int(options.normal_neighbours)))
            pc.orient_normals_towards_camera_location(np.zeros(3))
            normals = np.asarray(pc.normals, np.float64)
    return Cloud(keep=keep, points=pts[keep], colours=col[keep], normals=normals,
                 outliers=int((~keep).sum()))


def ply_bytes(points: np.ndarray, colours: np.ndarray, normals: np.ndarray | None = None) -> bytes:
    """A binary little-endian PLY in Open3D's layout: points (N, 3) float64, normals (N, 3) or
    None, colours (N, 3) uint8 RGB.  -> the file's bytes."""
    n = len(points)
    fields = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    if normals is not None:
        fields += [("nx", "<f8"), ("ny", "<f8"), ("nz", "<f8")]
    fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(n, dtype=fields)
    for i, k in enumerate("xyz"):
        rec[k] = points[:, i]
        if normals is not None:
            rec["n" + k] = normals[:, i]
    for i, k in enumerate(("red", "green", "blue")):
        rec[k] = colours[:, i]
    props = "".join(f"property {'double' if t == '<f8' else 'uchar'} {k}\n" for k, t in fields)
    head = (f"ply\nformat binary_little_endian 1.0\ncomment Created by twoview\n"
            f"element vertex {n}\n{props}end_header\n")
    return head.encode("ascii") + rec.tobytes()


def write_ply(path: str | Path, cloud: Cloud, camera_centres: np.ndarray | None = None) -> int:
    """Write ``cloud`` as a PLY (ply_bytes), atomically; camera_centres: optional (C, 3)
    appended as vertices coloured red (camera 1) and green (camera 2), with zero normals.  Returns the number of vertices."""
    pts, col, nrm = cloud.points, cloud.colours, cloud.normals
    if camera_centres is not None:
        cc = np.asarray(camera_centres, np.float64).reshape(-1, 3)
        marks = np.array([[255, 0, 0], [0, 255, 0]], np.uint8)[: len(cc)]
        pts, col = np.vstack([pts, cc]), np.vstack([col, marks])
        nrm = None if nrm is None else np.vstack([nrm, np.zeros_like(cc)])
    write_bytes_atomic(path, ply_bytes(pts, col, nrm))
    return len(pts)


# ---------------------------------------------------------------- flow.png

def thin_on_grid(x_px: np.ndarray, cell_px: float) -> np.ndarray:
    """Indices of at most one point per square cell of side cell_px: the one nearest the cell's
    centre (ties to the lower index).  x_px (N, 2).  -> (K,) int, sorted."""
    if len(x_px) == 0:
        return np.zeros(0, int)
    cell = np.floor(x_px / cell_px).astype(np.int64)
    d = np.linalg.norm(x_px - (cell + 0.5) * cell_px, axis=1)
    cell -= cell.min(0)
    key = cell[:, 1] * (cell[:, 0].max() + 1) + cell[:, 0]
    order = np.lexsort((np.arange(len(x_px)), d, key))
    first = np.ones(len(order), bool)
    first[1:] = key[order][1:] != key[order][:-1]
    return np.sort(order[first])


def thin_arrows(a: np.ndarray, b: np.ndarray, shape: tuple[int, int], spacing: float,
                clearance: int = 3) -> np.ndarray:
    """Arrows a -> b ((N, 2) pixels of a (h, w) picture) that can be drawn without touching
    each other: accepted greedily, coarse grid first (one per 8, 4, 2, then 1 sample spacing,
    so the kept ones spread evenly), each kept only if its line stays ``clearance`` px away
    from those already kept.  -> (K,) indices, sorted."""
    import cv2
    h, w = shape
    occupied = np.zeros((h + 2, w + 2), np.uint8)
    seen, kept = np.zeros(len(a), bool), []
    pixels, ends = _line_pixels(a, b, w, h)
    for level in (8, 4, 2, 1):
        for i in thin_on_grid(a, level * spacing):
            if seen[i]:
                continue
            seen[i] = True
            p = pixels[ends[i]:ends[i + 1]]
            if len(p) == 0 or occupied[p[:, 1], p[:, 0]].any():
                continue
            kept.append(i)
            first, last = pixels[ends[i]], pixels[ends[i + 1] - 1]
            cv2.line(occupied, (int(first[0]), int(first[1])), (int(last[0]), int(last[1])), 1,
                     2 * clearance + 1)
    return np.sort(np.asarray(kept, int))


def _line_pixels(a, b, w, h):
    """The pixels of every segment a_i -> b_i sampled at unit steps (max(2, |b - a| + 1)
    points, rounded, shifted by the 1 px border of thin_arrows' mask and kept inside it), all
    at once.  -> (pixels (P, 2) int, ends (N + 1,): segment i is pixels[ends[i]:ends[i + 1]])."""
    if len(a) == 0:
        return np.zeros((0, 2), int), np.zeros(1, int)
    n = np.maximum(2, np.linalg.norm(b - a, axis=1).astype(int) + 1)
    seg = np.repeat(np.arange(len(a)), n)
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    k = np.arange(len(seg)) - start[seg]
    t = np.where(k == n[seg] - 1, 1.0, k * (1.0 / (n[seg] - 1.0)))    # as np.linspace(0, 1, n)
    p = np.round(a[seg] + t[:, None] * (b[seg] - a[seg])).astype(int) + 1
    ok = (p[:, 0] >= 0) & (p[:, 0] < w + 2) & (p[:, 1] >= 0) & (p[:, 1] < h + 2)
    ends = np.concatenate([[0], np.cumsum(np.bincount(seg[ok], minlength=len(a)))])
    return p[ok], ends


def write_flow_overlay(path: str | Path, picture_rgb: np.ndarray, scale: float, x1_px: np.ndarray,
                       x2_px: np.ndarray, classes: np.ndarray, counts: dict, title: str) -> int:
    """flow.png: every sample as a dot over image 1 in its class's colour (Okabe-Ito), the
    displacement x2 - x1 as arrows, thinned (thin_arrows) so that none touches another, a title
    and a legend with the counts.

    picture_rgb (h, w, 3) uint8: image 1 resized by ``scale``; x1_px, x2_px (N, 2) in the
    images' pixels; classes (N,) str: keys of CLASSES; counts: {"sampled", "used", "rejected":
    {reason: n}} (PairResult.counts).  Returns the number of arrows drawn.
    """
    import cv2
    classes = np.asarray(classes)
    unknown = set(np.unique(classes).tolist()) - set(CLASSES)
    if unknown:
        raise InputError(f"unknown sample classes {sorted(unknown)}; expected {sorted(CLASSES)}")
    img = np.ascontiguousarray((0.55 * picture_rgb[:, :, ::-1]).astype(np.uint8))
    a, b = np.asarray(x1_px, float) * scale, np.asarray(x2_px, float) * scale
    bgr = {k: OKABE_ITO[c][::-1] for k, (_, c) in CLASSES.items()}
    has_arrow = np.isfinite(b).all(1) & (classes != "out_of_image")
    drawn = np.flatnonzero(has_arrow)[thin_arrows(a[has_arrow], b[has_arrow], img.shape[:2],
                                                  max(_spacing(a), 1.0))]
    drawn_set = set(drawn.tolist())
    for k in CLASSES:
        for i in np.flatnonzero(classes == k):
            p = _pt(a[i])
            if k == "out_of_image":
                cv2.drawMarker(img, p, bgr[k], cv2.MARKER_TILTED_CROSS, 7, 1, cv2.LINE_AA)
                continue
            cv2.circle(img, p, 2, bgr[k], -1, cv2.LINE_AA)
            if i in drawn_set:
                cv2.arrowedLine(img, p, _pt(b[i]), bgr[k], 1, cv2.LINE_AA, tipLength=0.2)
    img = _banner(img, title, counts, classes, bgr, len(drawn))
    # zlib level 1 with the Sub filter alone: lossless, the size of OpenCV's adaptive filter
    # choice (+1 %) in 0.7x its time on this picture (bench/README.md, flow.png)
    ok, png = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1,
                                         cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB])
    if not ok:
        raise OutputError(f"OpenCV could not encode {path}")
    write_bytes_atomic(path, png.tobytes())
    return len(drawn)


def _pt(v):
    return int(round(float(v[0]))), int(round(float(v[1])))


def _spacing(a):
    """Median distance between neighbouring samples of a regular grid (N, 2), pixels."""
    xs, ys = np.unique(np.round(a[:, 0], 3)), np.unique(np.round(a[:, 1], 3))
    steps = np.concatenate([np.diff(xs), np.diff(ys)])
    return float(np.median(steps)) if len(steps) else 1.0


def _banner(img, title, counts, classes, bgr, n_drawn):
    """img with a title bar above and a legend bar below (swatch, label, count per class)."""
    import cv2
    font, fs, th, line = cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1, 20
    rej = counts.get("rejected", {})
    rows = [("used", f"used: {counts.get('used', 0)}")]
    if (classes == "rejected").any():        # the two flow-consistent reasons not told apart
        rows.append(("rejected", f"rejected: forward-backward {rej.get('forward_backward', 0)}"
                                 f" + robust outlier {rej.get('robust_outlier', 0)}"))
    else:
        rows += [(k, f"{CLASSES[k][0]}: {rej.get(k, 0)}")
                 for k in ("robust_outlier", "forward_backward", "silhouette") if k in rej]
    rows.append(("out_of_image", f"{CLASSES['out_of_image'][0]}: {rej.get('out_of_image', 0)}"))
    w = img.shape[1]
    cols = 2 if w >= 720 else 1
    n_lines = -(-len(rows) // cols) + 1
    top = np.full((30, w, 3), 255, np.uint8)
    cv2.putText(top, title, (8, 21), font, 0.6, (0, 0, 0), th, cv2.LINE_AA)
    bottom = np.full((10 + line * n_lines, w, 3), 255, np.uint8)
    for j, (k, text) in enumerate(rows):
        x, y = 10 + (j % cols) * (w // cols), 18 + line * (j // cols)
        cv2.rectangle(bottom, (x, y - 10), (x + 14, y + 2), bgr[k], -1)
        cv2.putText(bottom, text, (x + 22, y), font, fs, (0, 0, 0), th, cv2.LINE_AA)
    cv2.putText(bottom, f"{counts.get('sampled', len(classes))} samples (dots); arrows x1 -> x2, "
                f"{n_drawn} drawn (thinned where they would overlap)", (10, 18 + line * (n_lines - 1)),
                font, fs, (60, 60, 60), th, cv2.LINE_AA)
    return np.vstack([top, img, bottom])

"""The 3-D view of the HTML reports as plain data for the page's three.js viewer (viewer.js,
which takes it as JSON): coloured points, every camera as a frustum, the path of camera centres
(the baseline for a pair), and where to look from.

Poses are ``cam_from_world``: ``x_cam = R @ x_world + t``, the camera centre is ``-R.T @ t`` and
its viewing rays are ``R.T @ K^-1 [u, v, 1]``.  For a pair the world is camera 1 (R = I, t = 0)
and camera 2 is (R, T) of ``x2 = R @ x1 + T``.
"""

import base64
from dataclasses import dataclass

import numpy as np

#: Points drawn at most (the rest are in points.ply): keeps a 100k-point page under 5 MB.
MAX_VIEW_POINTS = 20_000
#: Camera colours, in order (the PLY's red and green for a pair), then grey.
CAMERA_COLOURS = ("#d62728", "#2ca02c")
OTHER_CAMERA = "#555555"
#: The baseline / camera path.
PATH_COLOUR = "#1f77b4"
#: The size of a point's dot in CSS pixels.
POINT_SIZE_PX = 3


@dataclass(frozen=True)
class SceneView:
    """One 3-D view as viewer.js takes it (``view``: a JSON-ready dict, see ``scene_view``);
    shown and total: the points drawn and the points there are."""

    view: dict
    shown: int
    total: int


@dataclass(frozen=True)
class CameraView:
    """One camera to draw: R (3, 3) and t (3,) cam_from_world, K (3, 3), size (width, height) in
    pixels, its name and colour."""

    name: str
    R: np.ndarray
    t: np.ndarray
    K: np.ndarray
    size: tuple[int, int]
    colour: str = OTHER_CAMERA

    @property
    def centre(self) -> np.ndarray:
        """(3,) -R^T t, world coordinates."""
        return -np.asarray(self.R, float).T @ np.asarray(self.t, float)


def subsample(n: int, limit: int = MAX_VIEW_POINTS, seed: int = 0) -> np.ndarray:
    """Sorted indices of at most ``limit`` of n points, drawn without replacement (seeded, so
    a page is the same on every run)."""
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, limit, replace=False))


def b64(a: np.ndarray, dtype: str) -> str:
    """An array's bytes as ``dtype`` (e.g. ``"<f4"``, ``"u1"``), C order, in base64: 4 bytes a
    coordinate instead of ~20 as decimal text; viewer.js decodes it into a typed array."""
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def frustum_corners(cam: CameraView, depth: float) -> np.ndarray:
    """(4, 3) world points of the image corners at ``depth`` along the optical axis."""
    w, h = cam.size
    uv1 = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float)
    rays = np.linalg.solve(np.asarray(cam.K, float), uv1.T).T        # z = 1 in the camera
    return cam.centre + depth * rays @ np.asarray(cam.R, float)      # R^T applied to each row


def segments(polylines: list[np.ndarray]) -> list[float]:
    """Polylines (each (k, 3)) as line segments, flat: x, y, z of both ends of each segment,
    (sum of (k - 1) * 6,), the layout of THREE.LineSegments' positions."""
    pairs = [np.hstack([p[:-1], p[1:]]) for p in map(np.asarray, polylines) if len(p) > 1]
    return [float(v) for v in np.vstack(pairs).ravel()] if pairs else []


def frustum_layer(cam: CameraView, depth: float) -> dict:
    """A camera as its pyramid of lines from the centre to the image corners at ``depth``,
    the image rectangle, and a tick on its top edge (which way is up)."""
    c, k = cam.centre, frustum_corners(cam, depth)
    segs = [np.array([c, p]) for p in k] + [np.vstack([k, k[:1]])]
    segs.append(np.array([k[0] + 0.35 * (k[1] - k[0]), 0.5 * (k[0] + k[1]) + 0.15 * (k[0] - k[3]),
                          k[0] + 0.65 * (k[1] - k[0])]))
    return {"name": cam.name, "colour": cam.colour, "segments": segments(segs), "dashed": False,
            "markers": False}


def points_layer(points: np.ndarray, colours: np.ndarray, name: str) -> dict:
    """Points (N, 3) coloured by colours (N, 3) uint8 RGB: positions as float32 and colours as
    bytes, both in base64 (``b64``), N and the size of a dot in CSS pixels."""
    return {"name": name, "n": int(len(points)), "xyz": b64(points, "<f4"),
            "rgb": b64(colours, "u1"), "size": POINT_SIZE_PX}


def _frustum_depth(centres: np.ndarray, points: np.ndarray) -> float:
    """A frustum depth that fits the scene: a third of the median step between consecutive
    camera centres, else a tenth of the points' median distance, else 1."""
    steps = np.linalg.norm(np.diff(centres, axis=0), axis=1) if len(centres) > 1 else np.zeros(0)
    steps = steps[steps > 1e-12]
    if len(steps):
        return float(np.median(steps)) / 3
    d = np.linalg.norm(points - centres[0], axis=1) if len(points) else np.zeros(0)
    return float(np.median(d)) / 10 if len(d) and np.median(d) > 0 else 1.0


def view_sphere(points: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, float]:
    """-> (centre (3,), radius) of the region to fit in the view: the box of the central 98 %
    of the points (a few flyaway points would shrink the scene to a dot) and every camera
    centre; the radius is 0.55 of the box's longest side (not 0 for a single point)."""
    pts = np.vstack([np.percentile(points, [1, 99], axis=0), centres]) if len(points) else centres
    lo, hi = pts.min(0), pts.max(0)
    return 0.5 * (lo + hi), 0.55 * max(float((hi - lo).max()), 1e-9)


def look(cameras: list[CameraView], points: np.ndarray, centres: np.ndarray) -> dict:
    """Where the viewer looks from: at the view_sphere's centre (``target``), the sphere fitted
    to the window (``radius``), from behind the first camera, a little above and to its right
    (``direction``, a unit vector from the target to the eye), image up (camera -y) up."""
    R0 = np.asarray(cameras[0].R, float) if cameras else np.eye(3)
    right, up, back = R0[0], -R0[1], -R0[2]          # camera 1's x, -y and -z in the world
    d = 1.3 * back + 0.8 * up + 0.5 * right
    mid, radius = view_sphere(points, centres)
    return {"target": [float(v) for v in mid], "radius": radius,
            "direction": [float(v) for v in d / np.linalg.norm(d)],
            "up": [float(v) for v in up]}


def scene_view(cameras: list[CameraView], points: np.ndarray | None,
               colours: np.ndarray | None, path_name: str = "baseline") -> SceneView:
    """The view: points (N, 3) with colours (N, 3) uint8 (None: no structure; non-finite
    points dropped, at most MAX_VIEW_POINTS drawn, see ``subsample``), each camera's frustum
    and the centres joined in order (``path_name``, dashed, a dot at each centre), looked at
    as ``look`` says.  view: {"points": points_layer or None, "lines": [layer, ...], "view":
    look}."""
    centres = np.array([c.centre for c in cameras], float).reshape(-1, 3)
    pts = np.zeros((0, 3)) if points is None else np.asarray(points, float).reshape(-1, 3)
    ok = np.isfinite(pts).all(1)
    pts = pts[ok]
    cols = np.zeros((len(pts), 3), np.uint8) if colours is None else np.asarray(colours)[ok]
    keep = subsample(len(pts))
    depth = _frustum_depth(centres, pts)
    lines = [frustum_layer(c, depth) for c in cameras]
    if len(centres) > 1:
        lines.append({"name": path_name, "colour": PATH_COLOUR, "segments": segments([centres]),
                      "dashed": True, "markers": True})
    layer = (points_layer(pts[keep], cols[keep], f"points ({len(keep)} of {len(pts)})")
             if len(pts) else None)
    view = {"points": layer, "lines": lines, "view": look(cameras, pts, centres)}
    return SceneView(view=view, shown=int(len(keep)), total=int(len(pts)))

"""The 3-D view of the HTML reports as a plotly figure (plain dicts in plotly's schema, so that
writing a report imports no plotly): coloured points, every camera as a frustum, the path of
camera centres (the baseline for a pair).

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


@dataclass(frozen=True)
class SceneFigure:
    """A plotly figure: data (traces) and layout, as plotly.js takes them; shown and total: the
    points drawn and the points there are."""

    data: list
    layout: dict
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


def typed_array(a: np.ndarray) -> dict:
    """plotly.js's typed-array form of a float vector (N,): float32, base64 (4 bytes a point
    instead of ~20 as decimal text)."""
    data = np.ascontiguousarray(a, dtype="<f4").tobytes()
    return {"dtype": "f4", "bdata": base64.b64encode(data).decode("ascii")}


def frustum_corners(cam: CameraView, depth: float) -> np.ndarray:
    """(4, 3) world points of the image corners at ``depth`` along the optical axis."""
    w, h = cam.size
    uv1 = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float)
    rays = np.linalg.solve(np.asarray(cam.K, float), uv1.T).T        # z = 1 in the camera
    return cam.centre + depth * rays @ np.asarray(cam.R, float)      # R^T applied to each row


def _lines(segments: list[np.ndarray]) -> dict:
    """Polylines (each (k, 3)) as one trace's x, y, z with None between them."""
    xyz = [[], [], []]
    for seg in segments:
        for i in range(3):
            xyz[i] += [float(v) for v in seg[:, i]] + [None]
    return dict(zip("xyz", xyz))


def frustum_trace(cam: CameraView, depth: float) -> dict:
    """A camera as its pyramid of lines from the centre to the image corners at ``depth``,
    the image rectangle, and a tick on its top edge (which way is up)."""
    c, k = cam.centre, frustum_corners(cam, depth)
    segs = [np.array([c, p]) for p in k] + [np.vstack([k, k[:1]])]
    segs.append(np.array([k[0] + 0.35 * (k[1] - k[0]), 0.5 * (k[0] + k[1]) + 0.15 * (k[0] - k[3]),
                          k[0] + 0.65 * (k[1] - k[0])]))
    return {"type": "scatter3d", "mode": "lines", "name": cam.name, **_lines(segs),
            "line": {"color": cam.colour, "width": 4}, "hoverinfo": "name"}


def points_trace(points: np.ndarray, colours: np.ndarray, name: str) -> dict:
    """Points (N, 3) coloured by colours (N, 3) uint8 RGB."""
    h = np.ascontiguousarray(colours, np.uint8).tobytes().hex()
    hexes = ["#" + h[i:i + 6] for i in range(0, len(h), 6)]
    return {"type": "scatter3d", "mode": "markers", "name": name,
            **{a: typed_array(points[:, i]) for i, a in enumerate("xyz")},
            "marker": {"size": 2.5, "color": hexes, "opacity": 1.0}, "hoverinfo": "skip"}


def _frustum_depth(centres: np.ndarray, points: np.ndarray) -> float:
    """A frustum depth that fits the scene: a third of the median step between consecutive
    camera centres, else a tenth of the points' median distance, else 1."""
    steps = np.linalg.norm(np.diff(centres, axis=0), axis=1) if len(centres) > 1 else np.zeros(0)
    steps = steps[steps > 1e-12]
    if len(steps):
        return float(np.median(steps)) / 3
    d = np.linalg.norm(points - centres[0], axis=1) if len(points) else np.zeros(0)
    return float(np.median(d)) / 10 if len(d) and np.median(d) > 0 else 1.0


def _scene_range(points: np.ndarray, centres: np.ndarray) -> dict:
    """Axis ranges over the central 98 % of the points (a few flyaway points would shrink the
    scene to a dot) and every camera centre, cubic so the aspect is true."""
    pts = np.vstack([np.percentile(points, [1, 99], axis=0), centres]) if len(points) else centres
    lo, hi = pts.min(0), pts.max(0)
    mid, half = 0.5 * (lo + hi), 0.55 * max(float((hi - lo).max()), 1e-9)
    return {a: {"range": [float(mid[i] - half), float(mid[i] + half)], "title": {"text": a}}
            for i, a in enumerate("xyz")}


def scene_figure(cameras: list[CameraView], points: np.ndarray | None,
                 colours: np.ndarray | None, path_name: str = "baseline") -> SceneFigure:
    """The plotly figure: points (N, 3) with colours (N, 3) uint8 (None:
    no structure; at most MAX_VIEW_POINTS drawn, see ``subsample``), each camera's frustum,
    and the centres joined in order (``path_name``).  Viewed from behind the first camera,
    image up (camera -y) up."""
    centres = np.array([c.centre for c in cameras], float).reshape(-1, 3)
    pts = np.zeros((0, 3)) if points is None else np.asarray(points, float).reshape(-1, 3)
    ok = np.isfinite(pts).all(1)
    pts = pts[ok]
    cols = np.zeros((len(pts), 3), np.uint8) if colours is None else np.asarray(colours)[ok]
    keep = subsample(len(pts))
    depth = _frustum_depth(centres, pts)
    data = [frustum_trace(c, depth) for c in cameras]
    if len(centres) > 1:
        data.append({"type": "scatter3d", "mode": "lines+markers", "name": path_name,
                     **_lines([centres]), "line": {"color": "#1f77b4", "width": 6, "dash": "dash"},
                     "marker": {"size": 3, "color": "#1f77b4"}})
    if len(pts):
        data.insert(0, points_trace(pts[keep], cols[keep], f"points ({len(keep)} of {len(pts)})"))
    R0 = np.asarray(cameras[0].R, float) if cameras else np.eye(3)
    right, up, back = R0[0], -R0[1], -R0[2]          # camera 1's x, -y and -z in the world
    layout = {"margin": {"l": 0, "r": 0, "t": 0, "b": 0}, "showlegend": True,
              "legend": {"x": 0, "y": 1}, "uirevision": "keep",
              "scene": {**{f"{a}axis": r for a, r in _scene_range(pts, centres).items()},
                        "aspectmode": "cube",
                        "camera": {"up": dict(zip("xyz", map(float, up))),
                                   "eye": dict(zip("xyz", map(float, 1.3 * back + 0.8 * up
                                                                     + 0.5 * right))),
                                   "center": {"x": 0, "y": 0, "z": 0}}}}
    return SceneFigure(data=data, layout=layout, shown=int(len(keep)), total=int(len(pts)))

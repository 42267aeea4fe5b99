"""A folder's reconstruction for the 3-D view: its cameras (cam_from_world per image) and its
coloured points, read from ``reconstruction/cameras.json`` and ``reconstruction/points.ply``.

cameras.json is read as ground_truth.load_ground_truth reads fountain-P11's (``{"cameras":
[{"image", "K", "R", "t"}, ...]}``, ``x_cam = R x_world + t``); each image's size is taken as
twice its principal point.  points.ply: binary
little-endian or ASCII, vertex properties x, y, z and optionally red, green, blue.
"""

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from .scene3d import CAMERA_COLOURS, OTHER_CAMERA, CameraView, SceneView, scene_view

RECONSTRUCTION = "reconstruction"
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2",
              "int16": "<i2", "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4",
              "uint": "<u4", "uint32": "<u4", "float": "<f4", "float32": "<f4",
              "double": "<f8", "float64": "<f8"}


def read_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """-> (points (N, 3) float64, colours (N, 3) uint8 or None) of a PLY's vertices.  Raises
    InputError for a file that is not such a PLY (list properties, big-endian, truncated)."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header")
    stop = data.find(b"\n", end)
    if not data.startswith(b"ply") or end < 0 or stop < 0:
        raise InputError(f"{path}: not a PLY file (no ply ... end_header)")
    head = data[:stop].decode("ascii", "replace").splitlines()
    try:
        fmt, props, n = _ply_header(head)
    except (IndexError, ValueError) as e:
        raise InputError(f"{path}: malformed PLY header ({e})") from e
    if not {"x", "y", "z"} <= {p for p, _ in props}:
        raise InputError(f"{path}: needs the vertex element first, with x, y, z")
    body = data[stop + 1:]
    try:
        if fmt == "binary_little_endian":
            rec = np.frombuffer(body, dtype=props, count=n)
        elif fmt == "ascii":
            rows = np.array(body.split()[: n * len(props)], float).reshape(n, len(props))
            rec = {p: rows[:, i] for i, (p, _) in enumerate(props)}
        else:
            raise InputError(f"{path}: PLY format {fmt!r} is not supported (binary_little_endian, ascii)")
    except ValueError as e:
        raise InputError(f"{path}: truncated or malformed PLY ({e})") from e
    pts = np.column_stack([np.asarray(rec[k], float) for k in "xyz"])
    names = {p for p, _ in props}
    cols = (np.column_stack([np.asarray(rec[k]) for k in ("red", "green", "blue")]).astype(np.uint8)
            if {"red", "green", "blue"} <= names else None)
    return pts, cols


def _ply_header(head: list[str]) -> tuple[str, list[tuple[str, str]], int]:
    """-> (format, the vertex element's [(property, numpy type)], its count); only when the
    vertex element comes first (otherwise no properties)."""
    fmt = next((ln.split()[1] for ln in head if ln.startswith("format")), "")
    props, n, in_vertex, first = [], 0, False, True
    for ln in head:
        w = ln.split()
        if w[:1] == ["element"]:
            in_vertex, first = w[1] == "vertex" and first, False
            n = int(w[2]) if in_vertex else n
        elif w[:1] == ["property"] and in_vertex:
            if w[1] not in _PLY_TYPES:
                raise ValueError(f"vertex property {' '.join(w[1:])} is not supported")
            props.append((w[-1], _PLY_TYPES[w[1]]))
    return fmt, props, n


def _natural(name: str):
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", name)]


def model_view(names: Sequence[str], R: np.ndarray, t: np.ndarray, points: np.ndarray | None,
               colours: np.ndarray | None, K: np.ndarray | None = None,
               sizes: Sequence[tuple[int, int]] | None = None) -> SceneView:
    """The 3-D view of a model: camera i is ``x_cam = R[i] @ x_world + t[i]`` (R (M, 3, 3),
    t (M, 3)), drawn as a frustum named names[i] (K (M, 3, 3) and sizes (width, height) per
    camera; default a unit camera of 4:3), the centres joined in the given order, and the
    points (N, 3) with colours (N, 3) uint8 (subsampled to scene3d.MAX_VIEW_POINTS)."""
    R, t = np.asarray(R, float).reshape(-1, 3, 3), np.asarray(t, float).reshape(-1, 3)
    Ks = np.tile(np.array([[1.0, 0, 0.5], [0, 1.0, 0.375], [0, 0, 1]]), (len(R), 1, 1)) \
        if K is None else np.asarray(K, float).reshape(-1, 3, 3)
    if sizes is None:
        sizes = [(2 * k[0, 2], 2 * k[1, 2]) for k in Ks]
    cams = [CameraView(name=str(n), R=r, t=tt, K=k, size=tuple(s),
                       colour=CAMERA_COLOURS[0] if i == 0 else OTHER_CAMERA)
            for i, (n, r, tt, k, s) in enumerate(zip(names, R, t, Ks, sizes))]
    return scene_view(cams, points, colours, path_name="camera path")


def read_model(folder: str | Path) -> SceneView | None:
    """The view of ``folder/reconstruction`` (cameras.json + points.ply; cameras in natural
    order of their image names), or None when either file is missing.  Raises InputError for
    unreadable files."""
    from ..ground_truth import load_ground_truth
    rec = Path(folder) / RECONSTRUCTION
    cams, ply = rec / "cameras.json", rec / "points.ply"
    if not (cams.is_file() and ply.is_file()):
        return None
    gt = load_ground_truth(cams, registered_only=True)
    names = sorted(gt, key=_natural)
    try:
        pts, cols = read_ply(ply)
    except OSError as e:
        raise InputError(f"cannot read {ply}: {e.strerror or e}") from e
    K = np.array([gt[n][0] for n in names])
    return model_view(names, np.array([gt[n][1] for n in names]),
                      np.array([gt[n][2] for n in names]), pts, cols, K)

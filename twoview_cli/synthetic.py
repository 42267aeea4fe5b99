"""The simulation set-up of Weng et al. (1989), Section V: one seedable generator for tests,
bench/ and ``twoview simulate``.

Points uniform in a cube of side ``object_size`` centred ``object_distance`` in front of the
camera; focal length 1; square image of side ``image_size``; ``resolution`` x ``resolution``
pixels; rotation about an axis through the projection centre, then translation:
``x2 = R @ x1 + T``.  Only points visible in both views are kept.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .motion.linalg import rotation_exp


@dataclass(frozen=True)
class Scene:
    """A synthetic two-view scene.

    points1, points2 (N, 3): 3-D points at t1 and t2 (camera coordinates).
    x1_n, x2_n (N, 2): exact projections; x1_obs, x2_obs (N, 2): observed (rounded if asked).
    R (3, 3), T (3,): the true motion, ``x2 = R @ x1 + T`` (T not normalised).
    pixel_width: spacing p of the quantisation levels; sigma = p / sqrt(12) (Sec. V-B).
    """

    points1: np.ndarray
    points2: np.ndarray
    x1_n: np.ndarray
    x2_n: np.ndarray
    x1_obs: np.ndarray
    x2_obs: np.ndarray
    R: np.ndarray
    T: np.ndarray
    pixel_width: float
    image_size: float

    @property
    def sigma(self):
        return self.pixel_width / np.sqrt(12.0)

    @property
    def E(self):
        """True essential matrix ``[T_hat]_x R``, ||E|| = sqrt(2).  (3, 3)."""
        t = self.T / np.linalg.norm(self.T)
        return np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ self.R

    @property
    def depths(self):
        """True relative depths (z'_i, z_i) / ||T|| (N, 2), as (2.24)."""
        return np.column_stack([self.points2[:, 2], self.points1[:, 2]]) / np.linalg.norm(self.T)


def rotation_matrix(axis: Sequence[float] | np.ndarray, angle_deg: float) -> np.ndarray:
    """Rotation about ``axis`` (3,) by ``angle_deg`` degrees (right hand).  -> (3, 3)."""
    axis = np.asarray(axis, dtype=float)
    n = np.linalg.norm(axis)
    if n == 0:
        return np.eye(3)
    return rotation_exp(axis / n * np.radians(angle_deg))


def quantize(x: np.ndarray, image_size: float, resolution: int) -> np.ndarray:
    """Round coordinates x (N, 2) to the nearest of ``resolution`` uniformly spaced levels
    (pixel centres) -> (N, 2)."""
    p = image_size / resolution
    k = np.clip(np.round((x + image_size / 2) / p - 0.5), 0, resolution - 1)
    return -image_size / 2 + (k + 0.5) * p


def make_scene(n_points: int = 12, axis: Sequence[float] | np.ndarray = (1.0, 0.9, 0.8),
               angle_deg: float = 5.0, T: Sequence[float] | np.ndarray = (0.5, -0.5, -3.0),
               object_size: float = 10.0, object_distance: float = 11.0,
               image_size: float = 2.0, resolution: int = 256, rounding: bool = True,
               rng: np.random.Generator | int | None = None, points: np.ndarray | None = None,
               max_tries: int = 1000) -> Scene:
    """Generate one Section-V scene with ``n_points`` points visible in both views.

    axis (3,) and angle_deg: the rotation (right hand); T (3,): the translation, ``x2 = R x1 + T``.

    image_size: side of the square image; ``numpy.inf`` for no field-of-view limit (the 1984
    paper's set-up; needs rounding=False).
    rng: a numpy Generator or an int seed.  points: optional (M, 3) points at t1 to use instead
    of the random cube (for planar or other special configurations; invisible ones are dropped).
    Raises InputError if the motion leaves too few points visible.
    """
    if rounding and not np.isfinite(image_size):
        raise InputError("rounding needs a finite image size (pixels of image_size / resolution)")
    rng = np.random.default_rng(rng)
    R = rotation_matrix(axis, angle_deg)
    T = np.asarray(T, dtype=float)
    half = image_size / 2
    kept = []
    for _ in range(max_tries):
        if points is None:
            P = rng.uniform(-object_size / 2, object_size / 2, size=(max(4 * n_points, 64), 3))
            P[:, 2] += object_distance
        else:
            P = np.asarray(points, dtype=float)
        P2 = P @ R.T + T
        with np.errstate(divide="ignore", invalid="ignore"):
            x1, x2 = P[:, :2] / P[:, 2:3], P2[:, :2] / P2[:, 2:3]
        vis = ((P[:, 2] > 0) & (P2[:, 2] > 0) & (np.abs(x1) <= half).all(1)
               & (np.abs(x2) <= half).all(1))
        kept.append(P[vis])
        if sum(len(k) for k in kept) >= n_points or points is not None:
            break
    P = np.concatenate(kept)[:n_points]
    if len(P) < n_points:
        raise InputError(f"only {len(P)} of {n_points} points are visible in both views")
    P2 = P @ R.T + T
    x1, x2 = P[:, :2] / P[:, 2:3], P2[:, :2] / P2[:, 2:3]
    if rounding:
        o1, o2 = quantize(x1, image_size, resolution), quantize(x2, image_size, resolution)
    else:
        o1, o2 = x1.copy(), x2.copy()
    return Scene(P, P2, x1, x2, o1, o2, R, T, image_size / resolution, image_size)

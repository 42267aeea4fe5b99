"""A textured prism (a box, or a many-sided prism standing in for a cylinder) on a black
background, photographed all round as on a turntable: every view rendered exactly, face by
face, by the homography of its plane (cv2.warpPerspective), with known cameras.  The
object-centric pairs of bench/bench_objects.py and tests/test_correspondences_objects.py.

World frame: y points down (image convention), the object stands on the turntable's axis
(the y axis), centred at the origin.  Cameras: x_cam = R x_world + t, pixels = K x_cam / z
(OpenCV centres: the top-left pixel at (0, 0))."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TurntableView:
    """image (H, W) uint8, R (3, 3), t (3,): the view's world-to-camera pose."""

    image: np.ndarray
    R: np.ndarray
    t: np.ndarray


def orbit_camera(azimuth_deg: float, elevation_deg: float, distance: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) of a camera on a circle round the y axis, looking at the origin,
    raised by elevation_deg above the horizontal plane, with its x axis horizontal."""
    a, e = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    C = distance * np.array([np.sin(a) * np.cos(e), -np.sin(e), -np.cos(a) * np.cos(e)])
    z = -C / np.linalg.norm(C)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    return R, -R @ C


def prism_faces(sides: int, radius: float, height: float) -> list[tuple[np.ndarray, ...]]:
    """Faces of an upright regular prism: [(P0, a, b, normal)], P0 the face's top-left corner
    seen from outside, a along its width, b along its height (all (3,)); the side faces first
    (in order round the axis), the top cap last (its a, b span the cap's bounding square)."""
    ang = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    top = np.column_stack([radius * np.cos(ang), np.full(sides, -height / 2),
                           radius * np.sin(ang)])
    faces = []
    for k in range(sides):
        p, q = top[k], top[(k + 1) % sides]
        a, b = p - q, np.array([0.0, height, 0.0])
        n = np.cross(a, b)
        faces.append((q, a, b, n / np.linalg.norm(n)))
    r = radius
    faces.append((np.array([-r, -height / 2, -r]), np.array([2 * r, 0, 0.0]),
                  np.array([0, 0, 2 * r]), np.array([0.0, -1.0, 0.0])))
    return faces


def _face_homography(K, R, t, P0, a, b, tex_shape):
    """(3, 3) texture pixels (centres at integers) -> image pixels of the plane P0 + s a + u b."""
    ht, wt = tex_shape
    M = np.column_stack([R @ a / wt, R @ b / ht, R @ P0 + t])
    return K @ M @ np.array([[1.0, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])


def render_prism(textures: list, K: np.ndarray, R: np.ndarray, t: np.ndarray,
                 size: tuple[int, int], sides: int = 4, radius: float = 0.5,
                 height: float = 1.0, ambient: float = 0.5, supersample: int = 2
                 ) -> np.ndarray:
    """Grey (H, W) float image of the prism from camera (K, R, t), size = (W, H), black
    background.  textures: sides + 1 uint8 images (side faces, then the top cap; the cap's
    texture is cut to the polygon), or 2 (one strip wrapped round all sides, then the cap).
    Lambertian shading under a light at the camera: ambient + (1 - ambient) cos(normal, view),
    so a face's brightness changes as the object turns, as it does on a real turntable.
    Rendered at `supersample` times the size and reduced by area averaging (anti-aliased)."""
    import cv2
    w, h = size
    S = np.diag([supersample, supersample, 1.0]) @ np.array(
        [[1.0, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])
    S[:2, 2] -= 0.5                       # image pixel centres at the supersampled grid
    Ks = S @ K
    out = np.zeros((h * supersample, w * supersample), np.float32)
    C = -R.T @ t
    faces = prism_faces(sides, radius, height)
    for k, (P0, a, b, n) in enumerate(faces):
        view = C - (P0 + 0.5 * a + 0.5 * b)
        cos = float(n @ view / np.linalg.norm(view))
        if cos <= 1e-3:
            continue                       # back face (the prism is convex: no occlusion)
        cap = k == len(faces) - 1
        tex = textures[-1] if cap else textures[k] if len(textures) > 2 else textures[0]
        if not cap and len(textures) == 2:             # the strip's k-th slice
            c0, c1 = (tex.shape[1] * np.array([k, k + 1]) // sides)
            tex = tex[:, c0:c1]
        tex = tex.astype(np.float32) * (ambient + (1 - ambient) * cos)
        mask = np.ones(tex.shape, np.float32)
        if cap:                             # the polygon inside the cap's square
            ang = 2 * np.pi * (np.arange(sides) + 0.5) / sides
            poly = (0.5 + 0.5 * np.column_stack([np.cos(ang), np.sin(ang)])) * tex.shape[::-1]
            mask = cv2.fillPoly(np.zeros(tex.shape, np.float32), [np.int32(poly - 0.5)], 1.0)
        H = _face_homography(Ks, R, t, P0, a, b, tex.shape)
        f = cv2.warpPerspective(tex * mask, H, out.shape[::-1], flags=cv2.INTER_LINEAR)
        m = cv2.warpPerspective(mask, H, out.shape[::-1], flags=cv2.INTER_LINEAR)
        out = out * (1 - m) + f
    return cv2.resize(out, (w, h), interpolation=cv2.INTER_AREA)


def turntable_views(textures: list, K: np.ndarray, size: tuple[int, int], step_deg: float,
                    n_views: int, sides: int = 4, elevation_deg: float = 20.0,
                    distance: float = 2.5, noise_std: float = 2.0, seed: int = 0,
                    **render) -> list[TurntableView]:
    """n_views views step_deg apart round the prism, each with Gaussian noise (grey levels)
    and rounded to uint8.  Deterministic for a given seed."""
    rng = np.random.default_rng(seed)
    views = []
    for i in range(n_views):
        R, t = orbit_camera(i * step_deg, elevation_deg, distance)
        img = render_prism(textures, K, R, t, size, sides, **render)
        img = np.clip(np.round(img + rng.normal(0, noise_std, img.shape)), 0, 255)
        views.append(TurntableView(img.astype(np.uint8), R, t))
    return views

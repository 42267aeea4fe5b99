"""Synthetic planar, near-planar, pure-rotation and general two-view scenes in pixel units,
shared by test_homography.py, test_configuration.py and bench/bench_planar.py; and
semi-synthetic image pairs of a textured plane (render_plane_pair).

Camera: focal F_PX pixels, square image of 2 * HALF focal units (1000 x 1000 px).
Motion ``x2 = R @ x1 + T`` (camera 1 -> camera 2).
"""

from dataclasses import dataclass

import cv2
import numpy as np

from twoview_cli.synthetic import rotation_matrix

F_PX = 1000.0
HALF = 0.5


@dataclass(frozen=True)
class PixelScene:
    """x1, x2 (N, 2): exact calibrated projections; x1_obs, x2_obs: with noise (and outliers);
    R (3, 3), T (3,); normal (3,) or None; on_plane (N,) bool; P1 (N, 3) points at t1."""

    x1: np.ndarray
    x2: np.ndarray
    x1_obs: np.ndarray
    x2_obs: np.ndarray
    R: np.ndarray
    T: np.ndarray
    normal: "np.ndarray | None"
    on_plane: np.ndarray
    P1: np.ndarray


def random_rotation(rng, max_deg):
    """Rotation about a uniform random axis by an angle uniform in (0.5, max_deg) degrees."""
    return rotation_matrix(rng.normal(size=3), rng.uniform(0.5, max_deg))


def _rays(rng, m):
    u = rng.uniform(-HALF, HALF, (m, 2))
    return np.column_stack([u, np.ones(m)])


def make_pixel_scene(rng, kind, n=400, sigma_px=0.5, off_plane=0.0, outliers=0.0,
                     R=None, T=None, normal=None, distance=10.0, max_rotation_deg=15.0):
    """One scene.  kind: "planar" (plane n . X = distance, a fraction ``off_plane`` of the
    points moved 20-40 % in depth off it), "rotation" (T = 0, depths 5-15) or "general"
    (Weng et al. Sec. V cube: depths 6-16, x, y within the field of view).
    outliers: fraction of points whose x2 is replaced by a uniform random position."""
    R = random_rotation(rng, max_rotation_deg) if R is None else np.asarray(R, float)
    if T is None:
        T = np.zeros(3) if kind == "rotation" else rng.normal(size=3)
        if kind != "rotation":
            T *= rng.uniform(0.5, 2.5) / np.linalg.norm(T)
    T = np.asarray(T, float)
    if kind == "planar" and normal is None:
        normal = np.array([*rng.normal(scale=0.35, size=2), 1.0])
    if normal is not None:
        normal = np.asarray(normal, float) / np.linalg.norm(normal)
    kept, count = [], 0
    while count < n:
        X = _rays(rng, 4 * n)
        if kind == "planar":
            z = distance / (X @ normal)
            shift = rng.uniform(0.2, 0.4, len(X)) * rng.choice([-1, 1], len(X))
            flag = rng.uniform(size=len(X)) >= off_plane
            z = np.where(flag, z, z * (1 + shift))
        else:
            z = rng.uniform(5.0, 15.0, len(X)) if kind == "rotation" else rng.uniform(6.0, 16.0, len(X))
            flag = np.zeros(len(X), bool)
        P = X * z[:, None]
        P2 = P @ R.T + T
        ok = (z > 0) & (P2[:, 2] > 0.1)
        with np.errstate(divide="ignore", invalid="ignore"):
            x2 = P2[:, :2] / P2[:, 2:]
        ok &= (np.abs(x2) <= HALF).all(1)
        kept.append((P[ok], flag[ok]))
        count += int(ok.sum())
    P = np.concatenate([k[0] for k in kept])[:n]
    on = np.concatenate([k[1] for k in kept])[:n]
    P2 = P @ R.T + T
    x1, x2 = P[:, :2] / P[:, 2:], P2[:, :2] / P2[:, 2:]
    s = sigma_px / F_PX
    o1, o2 = x1 + rng.normal(0, s, x1.shape), x2 + rng.normal(0, s, x2.shape)
    bad = rng.uniform(size=n) < outliers
    o2[bad] = rng.uniform(-HALF, HALF, (int(bad.sum()), 2))
    return PixelScene(x1, x2, o1, o2, R, T, normal, on, P)


def render_plane_pair(texture, K, R, T, normal, d, noise, quality, seed=0, supersample=1):
    """Two views (uint8 BGR) of the plane ``normal . X1 = d`` textured with ``texture`` (the
    view of camera 1): image 2 = warpPerspective by K (R + T n^T / d) K^-1; then Gaussian
    noise of ``noise`` grey levels and JPEG ``quality`` on both.  supersample > 1: both views
    rendered at that many times the size (the texture enlarged bicubically, image 2 warped
    bilinearly there) and averaged down over each pixel's area, as a sensor integrates; 1:
    image 2 is one bicubic resampling of the texture and image 1 the texture itself."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    H = K @ (R + np.outer(T, n) / d) @ np.linalg.inv(K)
    h, w = texture.shape[:2]
    if supersample > 1:
        f = int(supersample)
        S = np.array([[f, 0, (f - 1) / 2], [0, f, (f - 1) / 2], [0, 0, 1.0]])   # pixel centres
        big = cv2.resize(texture, (w * f, h * f), interpolation=cv2.INTER_CUBIC)
        big2 = cv2.warpPerspective(big, S @ H @ np.linalg.inv(S), (w * f, h * f),
                                   flags=cv2.INTER_LINEAR)
        views = [cv2.resize(b, (w, h), interpolation=cv2.INTER_AREA) for b in (big, big2)]
    else:
        views = [texture, cv2.warpPerspective(texture, H, (w, h), flags=cv2.INTER_CUBIC)]
    rng = np.random.default_rng(seed)
    out = []
    for img in views:
        noisy = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
        out.append(cv2.imdecode(cv2.imencode(".jpg", noisy, [cv2.IMWRITE_JPEG_QUALITY, quality])[1],
                                cv2.IMREAD_COLOR))
    return out


def render_board_and_room(tex, K, R, T, n, rng):
    """Both views (uint8 BGR, Gaussian noise of 2 grey levels, JPEG 90) of a scene whose
    bright board region of the chessboard view ``tex`` (blurred grey > 90) is a plane at
    distance 1 (normal n) and the rest a fronto-parallel background plane at distance 3."""
    g = cv2.GaussianBlur(cv2.cvtColor(tex, cv2.COLOR_BGR2GRAY), (31, 31), 0)
    board = (g > 90).astype(np.uint8)
    h, w = board.shape
    Hb = K @ (R + np.outer(T, n)) @ np.linalg.inv(K)
    Hg = K @ (R + np.outer(T, (0.0, 0.0, 1.0)) / 3.0) @ np.linalg.inv(K)
    mb = cv2.warpPerspective(board, Hb, (w, h), flags=cv2.INTER_NEAREST)[..., None]
    im2 = np.where(mb > 0, cv2.warpPerspective(tex, Hb, (w, h), flags=cv2.INTER_CUBIC),
                   cv2.warpPerspective(tex, Hg, (w, h), flags=cv2.INTER_CUBIC))
    out = []
    for im in (tex, im2):
        noisy = np.clip(im + rng.normal(0, 2.0, im.shape), 0, 255).astype(np.uint8)
        out.append(cv2.imdecode(cv2.imencode(".jpg", noisy, [cv2.IMWRITE_JPEG_QUALITY, 90])[1],
                                cv2.IMREAD_COLOR))
    return out

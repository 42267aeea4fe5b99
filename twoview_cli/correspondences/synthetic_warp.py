"""Synthetic image pairs with known correspondences, made by warping a real image: a
homography, or a rigid camera motion over a smooth depth map.  Shared by the tests and
bench/bench_correspondences.py."""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WarpPair:
    """image1 (H1, W1), image2 (H2, W2) uint8 and the exact map x2 = to2(x1) for (N, 2) pixels."""

    image1: np.ndarray
    image2: np.ndarray
    to2: object


def _degrade(img, rng, noise_std, jpeg_quality):
    import cv2
    out = img.astype(np.float64)
    if noise_std:
        out = out + rng.normal(0.0, noise_std, out.shape)
    out = np.clip(np.round(out), 0, 255).astype(np.uint8)
    if jpeg_quality:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    return out


def _render(image1, inverse_map, size2):
    import cv2
    w2, h2 = size2
    X, Y = np.meshgrid(np.arange(w2, dtype=np.float64), np.arange(h2, dtype=np.float64))
    src = inverse_map(np.column_stack([X.ravel(), Y.ravel()])).astype(np.float32)
    return cv2.remap(image1, src[:, 0].reshape(h2, w2), src[:, 1].reshape(h2, w2),
                     cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def similarity(shape: tuple[int, int], angle_deg: float, scale: float, tx: float, ty: float,
               persp: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(3, 3) homography: rotation by angle_deg and scale about the centre of an image of
    shape (h, w), then a shift (tx, ty) px, with a perspective row (persp)."""
    h, w = shape
    a = np.deg2rad(angle_deg)
    S = np.array([[scale * np.cos(a), -scale * np.sin(a), tx],
                  [scale * np.sin(a), scale * np.cos(a), ty], [persp[0], persp[1], 1.0]])
    C = np.array([[1, 0, w / 2], [0, 1, h / 2], [0, 0, 1.0]])
    return C @ S @ np.linalg.inv(C)


def homography_pair(image1: np.ndarray, H: np.ndarray, size2: "tuple | None" = None,
                    noise_std: float = 0.0, jpeg_quality: "int | None" = None,
                    rng: "np.random.Generator | None" = None) -> WarpPair:
    """Image 2 (size2 = (W2, H2), default image 1's) with image2(H x) = image1(x); H (3, 3)
    image-1 -> image-2 pixels.  Gaussian noise (grey levels) and JPEG on both images."""
    from .guidance import apply_homography
    rng = rng or np.random.default_rng(0)
    size2 = size2 or (image1.shape[1], image1.shape[0])
    Hinv = np.linalg.inv(H)
    img2 = _render(image1, lambda y: apply_homography(Hinv, y), size2)
    return WarpPair(_degrade(image1, rng, noise_std, jpeg_quality),
                    _degrade(img2, rng, noise_std, jpeg_quality),
                    lambda x: apply_homography(H, x))


def depth_pair(image1: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray,
               depth: Callable[[np.ndarray], np.ndarray], noise_std: float = 0.0,
               jpeg_quality: "int | None" = None,
               rng: "np.random.Generator | None" = None) -> WarpPair:
    """Image 2 of the scene of depth(x1_px (N, 2)) -> z (N,) seen by camera 1 (K (3, 3)),
    from camera 2 with x_c2 = R x_c1 + t (same K, same size).  The depth map must be smooth
    enough that the map has no folds (no occlusions); image 2 is rendered by inverting the map
    with a fixed-point iteration preconditioned by the homography of the mean depth."""
    rng = rng or np.random.default_rng(0)
    Kinv = np.linalg.inv(K)

    def to2(x):
        X = (np.column_stack([x, np.ones(len(x))]) @ Kinv.T) * depth(x)[:, None]
        q = (X @ R.T + t) @ K.T
        return q[:, :2] / q[:, 2:]

    h, w = image1.shape
    z0 = float(np.median(depth(np.array([[w / 2, h / 2], [0, 0], [w - 1, h - 1]]))))
    Hp = K @ (R + np.outer(t, [0, 0, 1]) / z0) @ Kinv          # plane z = z0 in camera 1
    Hpi = np.linalg.inv(Hp)
    from .guidance import apply_homography

    def inverse(y):
        x = apply_homography(Hpi, y)
        hy = apply_homography(Hpi, y)
        for _ in range(50):
            step = hy - apply_homography(Hpi, to2(x))
            x = x + step
            if np.nanmax(np.abs(step)) < 1e-6:
                break
        return x

    img2 = _render(image1, inverse, (w, h))
    return WarpPair(_degrade(image1, rng, noise_std, jpeg_quality),
                    _degrade(img2, rng, noise_std, jpeg_quality), to2)

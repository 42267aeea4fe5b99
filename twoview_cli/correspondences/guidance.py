"""Guidance for the dense flow: a global homography from sparse SIFT matches (ratio test,
MAGSAC++) on reduced images.  Image 2 is pre-aligned to image 1 with it, so the flow only has
to follow the residual parallax (issue 12: plain DIS loses track beyond ~3 fountain views).

All homographies map image-1 pixels to image-2 pixels, x2 ~ H @ [x1, 1], pixel centres at
integer coordinates (OpenCV)."""

from dataclasses import dataclass

import numpy as np

GUIDANCE_MODES = ("homography", "none")


@dataclass(frozen=True)
class Guidance:
    """H (3, 3): image-1 pixels -> image-2 pixels; kind: "homography" (from matches) or
    "scale" (the image-size ratio only: no guidance asked, or too few matches);
    matches / inliers: SIFT matches after the ratio test / MAGSAC++ inliers.
    points1_px, points2_px (matches, 2): those ratio-test matches in the pixels of the images
    H maps between (None without SIFT), found on copies whose longest side is side_px
    (image 1's): the cross-check reuses them (crosscheck/)."""

    H: np.ndarray
    kind: str
    matches: int
    inliers: int
    points1_px: np.ndarray | None = None
    points2_px: np.ndarray | None = None
    side_px: int = 0


def scale_matrix(sx: float, sy: float) -> np.ndarray:
    """(3, 3) map between pixel grids of one image at two sizes (x' + 0.5 = s (x + 0.5))."""
    return np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])


def size_homography(shape1: tuple, shape2: tuple) -> np.ndarray:
    """(3, 3) image-1 -> image-2 pixels of the size ratio alone (identity for equal sizes)."""
    return scale_matrix(shape2[1] / shape1[1], shape2[0] / shape1[0])


def _reduce(grey, max_side):
    import cv2
    h, w = grey.shape
    s = min(1.0, max_side / max(h, w))
    if s == 1.0:
        return grey, np.eye(3)
    size = (max(1, round(w * s)), max(1, round(h * s)))
    return (cv2.resize(grey, size, interpolation=cv2.INTER_AREA),
            scale_matrix(size[0] / w, size[1] / h))


def _plausible(H, shape1, shape2):
    """The warped image-1 corners form a convex quadrilateral of sane area in image 2."""
    h, w = shape1
    c = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float) - [0.5, 0.5, 0]
    q = c @ H.T
    if np.any(q[:, 2] <= 0):
        return False
    q = q[:, :2] / q[:, 2:]
    e = np.roll(q, -1, axis=0) - q
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    area = 0.5 * abs(np.sum(q[:, 0] * np.roll(q, -1, 0)[:, 1] - np.roll(q, -1, 0)[:, 0] * q[:, 1]))
    ratio = area / (shape2[0] * shape2[1])
    return bool((np.all(cross > 0) or np.all(cross < 0)) and 0.05 < ratio < 20)


def guidance_homography(grey1: np.ndarray, grey2: np.ndarray, max_side: int = 640,
                        ratio: float = 0.8, threshold_px: float = 6.0, min_inliers: int = 15,
                        seed: int = 0) -> Guidance:
    """Global homography image 1 -> image 2 from SIFT on images reduced to max_side.

    grey1 (H1, W1), grey2 (H2, W2) uint8, sizes may differ.  Lowe's ratio test, then
    cv2.findHomography with USAC_MAGSAC at threshold_px (reduced pixels: generous, since a
    homography only approximates a 3-D scene and the flow absorbs the parallax).  Falls back to
    the size ratio (kind "scale") when fewer than min_inliers survive or the homography folds
    the image.  -> Guidance.
    """
    import cv2
    r1, A1 = _reduce(grey1, max_side)
    r2, A2 = _reduce(grey2, max_side)
    fallback = size_homography(grey1.shape, grey2.shape)
    sift = cv2.SIFT_create(nfeatures=2000)
    k1, d1 = sift.detectAndCompute(r1, None)
    k2, d2 = sift.detectAndCompute(r2, None)
    if d1 is None or d2 is None or len(k1) < 2 or len(k2) < 2:
        return Guidance(fallback, "scale", 0, 0)
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(d1, d2, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    if len(good) < min_inliers:
        return Guidance(fallback, "scale", len(good), 0)
    p1 = np.float64([k1[m.queryIdx].pt for m in good]).reshape(-1, 2)
    p2 = np.float64([k2[m.trainIdx].pt for m in good]).reshape(-1, 2)
    points = dict(points1_px=apply_homography(np.linalg.inv(A1), p1),
                  points2_px=apply_homography(np.linalg.inv(A2), p2), side_px=int(max(r1.shape)))
    cv2.setRNGSeed(int(seed))
    Hr, mask = cv2.findHomography(p1, p2, cv2.USAC_MAGSAC, threshold_px, confidence=0.999,
                                  maxIters=2000)
    n_in = 0 if mask is None else int(mask.sum())
    if Hr is None or n_in < min_inliers:
        return Guidance(fallback, "scale", len(good), n_in, **points)
    H = np.linalg.inv(A2) @ Hr @ A1
    H = H / H[2, 2]
    if not _plausible(H, grey1.shape, grey2.shape):
        return Guidance(fallback, "scale", len(good), n_in, **points)
    return Guidance(H, "homography", len(good), n_in, **points)


def apply_homography(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """H (3, 3) applied to pixel points (N, 2) -> (N, 2) (NaN rows stay NaN)."""
    q = pts @ H[:, :2].T + H[:, 2]
    return q[:, :2] / q[:, 2:]


def warp_to_image1(grey2: np.ndarray, H: np.ndarray, shape1: tuple) -> np.ndarray:
    """Image 2 resampled on image 1's grid: out(x) = grey2(H x), (H1, W1) uint8 (bilinear,
    borders replicated so the flow sees no artificial edge)."""
    import cv2
    return cv2.warpPerspective(grey2, H, (shape1[1], shape1[0]),
                               flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_REPLICATE)

"""Guidance that is not one homography: the sparse SIFT matches that agree with one fundamental
matrix (MAGSAC++), interpolated to a dense map by OpenCV's edge-aware interpolator
(cv2.ximgproc, the EpicFlow interpolation: locally weighted affine fits over geodesic
neighbours).  Image 2 resampled through the map looks like image 1 wherever the matches reach,
face by face, whatever the shape of the object, so the dense flow only has to follow what
the matches did not explain.

Maps are (H, W, 2) float32: map[y, x] = the image-2 pixel of image-1 pixel (x, y)."""

import numpy as np


def fundamental_inliers(p1: np.ndarray, p2: np.ndarray, threshold_px: float,
                        seed: int = 0) -> np.ndarray:
    """(N,) bool: MAGSAC++ fundamental-matrix inliers of the matches p1, p2 (N, 2) pixels
    (all False with fewer than 8)."""
    import cv2
    if len(p1) < 8:
        return np.zeros(len(p1), bool)
    cv2.setRNGSeed(int(seed))
    F, mask = cv2.findFundamentalMat(p1, p2, cv2.USAC_MAGSAC, threshold_px, 0.999, 2000)
    if F is None or mask is None:
        return np.zeros(len(p1), bool)
    return mask.ravel()[:len(p1)].astype(bool)


def one_per_pixel(p1: np.ndarray, shape: tuple) -> np.ndarray:
    """Indices (sorted) of the matches to give cv2.ximgproc's EdgeAwareInterpolator: those
    inside the (h, w) image, one per pixel as it rounds them (``int(x + 0.5)``, clamped to the
    last column / row).  It seeds its geodesic regions at those pixels: of several matches on
    one pixel only one gets a region, the others none, so fewer matches are reachable than its
    K nearest neighbours; the missing neighbours are read as label -1, before the match array
    (garbage: NaN transforms, a NaN flow field, or a segfault in its verifyHypothesis).  Seen
    on real pairs (SIFT gives one point several orientations) and reproduced with duplicated
    matches."""
    h, w = shape[:2]
    p = np.asarray(p1, np.float32)
    inside = np.flatnonzero(np.isfinite(p).all(1) & (p[:, 0] >= 0) & (p[:, 0] < w)
                            & (p[:, 1] >= 0) & (p[:, 1] < h))
    x = np.minimum((p[inside, 0] + np.float32(0.5)).astype(np.int64), w - 1)
    y = np.minimum((p[inside, 1] + np.float32(0.5)).astype(np.int64), h - 1)
    _, first = np.unique(y * w + x, return_index=True)
    return np.sort(inside[first])


def interpolated_map(grey1: np.ndarray, grey2: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                     shape1: tuple, A1: np.ndarray, A2: np.ndarray) -> np.ndarray:
    """Dense map from image 1 to image 2 (in the pixels of the images the flow runs on).

    grey1, grey2: the reduced copies the matches were found on (uint8), p1, p2 (N, 2) the
    matches in them; A1, A2 (3, 3): flow-resolution -> reduced pixels of each image; shape1:
    (h, w) of image 1 at flow resolution.  The edge-aware interpolator fills the reduced
    image 1's grid, the map is upsampled (bilinear) to shape1 and brought to image 2's
    flow-resolution pixels.  -> (h, w, 2) float32.
    """
    import cv2
    keep = one_per_pixel(p1, grey1.shape)
    p1, p2 = np.float32(p1)[keep], np.float32(p2)[keep]
    eai = cv2.ximgproc.createEdgeAwareInterpolator()
    eai.setK(int(min(128, len(p1))))
    c1, c2 = (cv2.cvtColor(g, cv2.COLOR_GRAY2BGR) for g in (grey1, grey2))
    flow = eai.interpolate(c1, p1.reshape(-1, 1, 2), c2, p2.reshape(-1, 1, 2))
    h, w = shape1
    X, Y = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    # reduced image-1 position of every flow-resolution pixel, and the flow sampled there
    xr = np.float32(A1[0, 0] * X + A1[0, 2])
    yr = np.float32(A1[1, 1] * Y + A1[1, 2])
    f = cv2.remap(flow, xr, yr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    B = np.linalg.inv(A2)                                  # reduced -> flow-res image 2
    return np.dstack([B[0, 0] * (xr + f[..., 0]) + B[0, 2],
                      B[1, 1] * (yr + f[..., 1]) + B[1, 2]]).astype(np.float32)


def sample_field(field: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear sample of a field (H, W, 2) at pixel positions pts (N, 2) -> (N, 2); NaN
    outside."""
    import cv2
    m = np.nan_to_num(pts, nan=-1e6).astype(np.float32).reshape(-1, 1, 2)
    out = cv2.remap(field, m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=(np.nan, np.nan))
    return out.reshape(-1, 2).astype(np.float64)


def remap_to_image1(grey2: np.ndarray, mapping: np.ndarray) -> np.ndarray:
    """Image 2 resampled on image 1's grid through a dense map: out(x) = grey2(map(x))."""
    import cv2
    return cv2.remap(grey2, mapping[..., 0], mapping[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)

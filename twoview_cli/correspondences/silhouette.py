"""Samples on a silhouette: where a sample's structure-tensor window reaches a textureless
background (an object on black, a masked image), the strong corner Shi-Tomasi finds there is
the boundary between object and background, not a fixed 3-D point: for an object it is an
occluding contour, for a masked image the projection of the mask, and the flow follows it by
a motion that is not the object's.  Measured on fountain-P11 masked to its sculpture, two views
apart, kept flow samples within 3 px of the black had a median epipolar error against the
ground truth of 4.0 px (3-6 px away: 0.57 px), those further in 0.12-0.16 px (bench/README.md).
The pose did not improve with them dropped (the estimate moves by more when any 3 samples
go), so find_correspondences runs the rule only when asked (silhouette=True).

Background is where the image's gradient energy is what its noise alone gives: the mean of
|grad I|^2 (central differences) over a block x block window at most NOISE_FACTOR times its
expectation for white noise of the image's std sigma_I, 4 sigma_I^2 (each central difference
has variance 2 sigma_I^2), among flat windows that survive an erosion by one block (so that a
flat stripe inside texture is not background), every pixel of each such window.  sigma_I is
estimated robustly from the image (noise_sigma), with a floor of quantisation size."""

import numpy as np

#: Background: mean squared gradient over the block at most this many times noise's own.
#: At 3 the bundled fountain-P11 views at 768 px were 2.0-5.1 % background and a pair lost
#: 3.6 % of its kept samples; at 2, 1.2 % (tests/test_correspondences_silhouette.py), and
#: black with noise 2 clipped at 0 (a real black background's: noise_sigma reads 1.0) is
#: still > 99 % background once every pixel of a flat window counts.
NOISE_FACTOR = 2.0
#: Smallest image noise std assumed (grey levels): 8-bit quantisation and JPEG's smoothing
#: leave a real image's estimate near it; an exactly black mask estimates 0.
MIN_SIGMA = 0.5
BLOCK = 7


def noise_sigma(grey: np.ndarray) -> float:
    """Robust image noise std (grey levels) of grey (H, W): the median absolute response of
    Immerkaer's (1996) Laplacian difference kernel [[1,-2,1],[-2,4,-2],[1,-2,1]] (std 6 sigma
    on white noise), scaled by 1.4826 to a std; texture occupies the tail, not the median.
    At least MIN_SIGMA."""
    import cv2
    k = np.float32([[1, -2, 1], [-2, 4, -2], [1, -2, 1]])
    r = cv2.filter2D(grey.astype(np.float32), -1, k, borderType=cv2.BORDER_REFLECT)
    # integer responses (|r| <= 16 * 255): the median from a histogram, not a sort
    counts = np.bincount(np.abs(r[1:-1, 1:-1]).astype(np.int32).ravel())
    med = int(np.searchsorted(np.cumsum(counts), (counts.sum() + 1) / 2))
    return max(MIN_SIGMA, 1.4826 * med / 6.0)


def background_mask(grey: np.ndarray, factor: float = NOISE_FACTOR,
                    block: int = BLOCK) -> np.ndarray:
    """(H, W) bool: textureless background of grey (H, W) uint8 (module docstring): every
    pixel of a block x block window whose mean of gx^2 + gy^2 (central differences) is
    <= factor * 4 sigma_I^2, among the windows left by an erosion with a block x block
    square (only flat regions at least a block across: no specks inside texture)."""
    import cv2
    g = grey.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=1, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=1, borderType=cv2.BORDER_REPLICATE)
    energy = cv2.blur(gx * gx + gy * gy, (block, block))
    flat = (energy <= factor * 4.0 * noise_sigma(grey) ** 2).astype(np.uint8)
    centres = cv2.erode(flat, np.ones((block, block), np.uint8))
    # opening (erode, dilate by block) and every pixel of each flat window (dilate by block)
    return cv2.dilate(centres, np.ones((2 * block - 1, 2 * block - 1), np.uint8)).astype(bool)


def window_touches(mask: np.ndarray, pts: np.ndarray, radius: int) -> np.ndarray:
    """(N,) bool: the (2 radius + 1)^2 window centred on each point (N, 2) px (rounded; the
    window clipped to the image) holds a True pixel of mask (H, W).  NaN points: False.
    One integral image, four look-ups per point."""
    import cv2
    h, w = mask.shape
    ok = np.isfinite(pts).all(1)
    c = np.round(np.where(ok[:, None], pts, 0)).astype(int)
    x0, x1 = np.clip(c[:, 0] - radius, 0, w), np.clip(c[:, 0] + radius + 1, 0, w)
    y0, y1 = np.clip(c[:, 1] - radius, 0, h), np.clip(c[:, 1] + radius + 1, 0, h)
    s = cv2.integral(mask.astype(np.uint8))
    n = s[y1, x1] - s[y0, x1] - s[y1, x0] + s[y0, x0]
    return ok & (n > 0)

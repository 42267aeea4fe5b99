"""Where the flow is sampled: the paper's cell centres, the most textured pixel of each cell, or
(the default) the budget of samples placed where the image has texture anywhere in it, spread
out by non-maximum suppression (largest minimum eigenvalue of the structure tensor,
cv2.cornerMinEigenVal, in each case)."""

import numpy as np

SAMPLING_MODES = ("spread", "texture", "grid")
#: Texture floor of "spread": a sample's min-eigenvalue (7 x 7 block, OpenCV's scaling) must
#: exceed this fraction of the image's strongest (0.001 put 518 of 1200 samples on the black
#: background of a turntable render with noise 2; 0.003 none, 0.01 kept 160 on its cylinder).
SPREAD_QUALITY = 0.003


def grid_points(width: int, height: int, grid: tuple) -> np.ndarray:
    """Pixel centres of a (gx, gy) grid spread evenly over the image, (gx*gy, 2) float64.

    The grid is inset by half a cell, so samples are cell centres (the paper's 13x13 on 512).
    """
    gx, gy = grid
    xs = (np.arange(gx) + 0.5) * width / gx - 0.5
    ys = (np.arange(gy) + 0.5) * height / gy - 0.5
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def textured_points(grey: np.ndarray, grid: tuple, block: int = 7,
                    inner: float = 0.5) -> np.ndarray:
    """One sample per cell of a (gx, gy) grid at the pixel of largest min-eigenvalue of the
    structure tensor (block x block window), searched in the central `inner` fraction of each
    cell so neighbouring samples stay at least (1 - inner) cells apart (their flow errors stay
    nearly independent, as Section III assumes).  grey (H, W) uint8 -> (gx*gy, 2) float64,
    integer pixel positions, in the order of grid_points.
    """
    import cv2
    h, w = grey.shape
    gx, gy = grid
    cw, ch = w / gx, h / gy
    sw, sh = max(1, int(cw * inner)), max(1, int(ch * inner))
    lam = cv2.cornerMinEigenVal(grey, block)
    # integer top-left corner of each cell's search window, centred on the cell centre
    x0 = np.clip(np.round((np.arange(gx) + 0.5) * cw - 0.5 * sw).astype(int), 0, w - sw)
    y0 = np.clip(np.round((np.arange(gy) + 0.5) * ch - 0.5 * sh).astype(int), 0, h - sh)
    iy = y0[:, None, None, None] + np.arange(sh)[None, None, :, None]      # (gy, 1, sh, 1)
    ix = x0[None, :, None, None] + np.arange(sw)[None, None, None, :]      # (1, gx, 1, sw)
    win = lam[iy, ix].reshape(gy, gx, sh * sw)
    k = win.argmax(-1)
    px = x0[None, :] + k % sw
    py = y0[:, None] + k // sw
    return np.column_stack([px.ravel(), py.ravel()]).astype(np.float64)


def spread_points(grey: np.ndarray, n: int, min_distance: float | None = None,
                  quality: float = SPREAD_QUALITY, block: int = 7) -> np.ndarray:
    """Up to n samples where the image has texture, spread over the whole image: local maxima
    of the structure tensor's minimum eigenvalue (block x block), strongest first, none closer
    than min_distance px to a stronger one (cv2.goodFeaturesToTrack, Shi-Tomasi), and none
    weaker than `quality` times the strongest (black background, sky and blank walls get none).

    min_distance defaults to half the spacing of n samples spread evenly over the image,
    sqrt(H W / n) / 2: on a fully textured image nearly the whole budget is placed, about as
    evenly as a grid; on an object filling a tenth of the frame the budget moves onto it, each
    sample at least a few LK windows' worth of pixels from the next (their flow errors nearly
    independent, as Section III assumes).  grey (H, W) uint8 -> (M, 2) float64, M <= n,
    integer pixel positions, strongest first.
    """
    import cv2
    h, w = grey.shape
    if min_distance is None:
        min_distance = 0.5 * np.sqrt(h * w / max(n, 1))
    pts = cv2.goodFeaturesToTrack(grey, maxCorners=int(n), qualityLevel=float(quality),
                                  minDistance=float(min_distance), blockSize=block)
    if pts is None:
        return np.zeros((0, 2))
    return pts.reshape(-1, 2).astype(np.float64)

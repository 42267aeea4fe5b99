"""Dense optical flow (OpenCV DIS or Farneback) sampled on a grid, with forward-backward and
out-of-image rejection.  Flow arrays are (H, W, 2) with [..., 0] = dx, in pixels."""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

DIS_PRESETS = {"ultrafast": 0, "fast": 1, "medium": 2}


def compute_flow(grey1, grey2, method="dis", preset="medium"):
    """Flow from grey1 to grey2 (uint8 (H, W)) -> (H, W, 2) float32."""
    import cv2
    if method == "dis":
        if preset not in DIS_PRESETS:
            raise InputError(f"DIS preset must be one of {sorted(DIS_PRESETS)}, got {preset!r}")
        dis = cv2.DISOpticalFlow_create(DIS_PRESETS[preset])
        return dis.calc(grey1, grey2, None)
    if method == "farneback":
        return cv2.calcOpticalFlowFarneback(grey1, grey2, None, 0.5, 5, 21, 5, 7, 1.5, 0)
    raise InputError(f"flow method must be 'dis' or 'farneback', got {method!r}")


def grid_points(width, height, grid):
    """Pixel centres of a (gx, gy) grid spread evenly over the image, (gx*gy, 2) float64.

    The grid is inset by half a cell, so samples are cell centres (the paper's 13x13 on 512).
    """
    gx, gy = grid
    xs = (np.arange(gx) + 0.5) * width / gx - 0.5
    ys = (np.arange(gy) + 0.5) * height / gy - 0.5
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def sample(flow, pts):
    """Bilinear sample of flow (H, W, 2) at pixel positions pts (N, 2) -> (N, 2); NaN outside."""
    import cv2
    m = pts.astype(np.float32).reshape(-1, 1, 2)
    out = cv2.remap(flow, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=(np.nan, np.nan))
    return out.reshape(-1, 2).astype(np.float64)


@dataclass(frozen=True)
class Correspondences:
    """Sampled correspondences in full-resolution pixel coordinates.

    x1_px, x2_px (N, 2): all samples (x2 NaN where undefined); keep (N,) bool: passed the flow
    tests; rejected: reason -> count; fb_error_px (N,): forward-backward error.
    """

    x1_px: np.ndarray
    x2_px: np.ndarray
    keep: np.ndarray
    rejected: dict
    fb_error_px: np.ndarray


def find_correspondences(grey1, grey2, grid=(32, 32), method="dis", preset="medium",
                         max_side=None, fb_threshold_px=1.0):
    """Dense flow both ways, sampled on a grid; reject forward-backward inconsistent samples
    (> fb_threshold_px) and targets outside image 2.  Flow may run at reduced resolution
    (longest side max_side); coordinates are returned at full resolution.  -> Correspondences.
    """
    import cv2
    h, w = grey1.shape
    s = 1.0
    if max_side and max(h, w) > max_side:
        s = max_side / max(h, w)
        size = (max(1, round(w * s)), max(1, round(h * s)))
        g1 = cv2.resize(grey1, size, interpolation=cv2.INTER_AREA)
        g2 = cv2.resize(grey2, size, interpolation=cv2.INTER_AREA)
        s = size[0] / w
    else:
        g1, g2 = grey1, grey2
    fwd = compute_flow(g1, g2, method, preset)
    bwd = compute_flow(g2, g1, method, preset)
    x1 = grid_points(w, h, grid)
    p1 = (x1 + 0.5) * s - 0.5                      # reduced-resolution pixel coordinates
    f = sample(fwd, p1)
    p2 = p1 + f
    b = sample(bwd, p2)
    fb = np.linalg.norm(f + b, axis=1) / s
    x2 = (p2 + 0.5) / s - 0.5
    inside = (np.isfinite(x2).all(1) & (x2[:, 0] >= -0.5) & (x2[:, 0] <= w - 0.5)
              & (x2[:, 1] >= -0.5) & (x2[:, 1] <= h - 0.5))
    consistent = inside & (fb <= fb_threshold_px)
    rejected = {"out_of_image": int((~inside).sum()),
                "forward_backward": int((inside & ~consistent).sum())}
    return Correspondences(x1, x2, consistent, rejected, np.where(inside, fb, np.nan))

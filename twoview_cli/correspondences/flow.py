"""Dense optical flow (OpenCV DIS or Farneback) on a guided (pre-aligned) pair, sampled once per
grid cell, with forward-backward and out-of-image rejection and a per-point noise shape.
Flow arrays are (H, W, 2) with [..., 0] = dx, in pixels."""

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..calibration.images import MIN_SIDE
from .guidance import (GUIDANCE_MODES, Guidance, apply_homography, guidance_homography,
                       scale_matrix, size_homography, warp_to_image1)
from .noise import covariance_shapes
from .linked import with_given_points
from .sampling import SAMPLING_MODES, grid_points, textured_points
from .subpixel import lk_track

DIS_PRESETS = {"ultrafast": 0, "fast": 1, "medium": 2}
SUBPIXEL_MODES = ("none", "lk")
FB_MODES = ("lk", "dense")


def compute_flow(grey1: np.ndarray, grey2: np.ndarray, method: str = "dis",
                 preset: str = "medium") -> np.ndarray:
    """Flow from grey1 to grey2 (uint8 (H, W), same size) -> (H, W, 2) float32."""
    import cv2
    if method == "dis":
        if preset not in DIS_PRESETS:
            raise InputError(f"DIS preset must be one of {sorted(DIS_PRESETS)}, got {preset!r}")
        dis = cv2.DISOpticalFlow_create(DIS_PRESETS[preset])
        return dis.calc(grey1, grey2, None)
    if method == "farneback":
        return cv2.calcOpticalFlowFarneback(grey1, grey2, None, 0.5, 5, 21, 5, 7, 1.5, 0)
    raise InputError(f"flow method must be 'dis' or 'farneback', got {method!r}")


def sample(flow: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear sample of flow (H, W, 2) at pixel positions pts (N, 2) -> (N, 2); NaN outside."""
    import cv2
    m = np.nan_to_num(pts, nan=-1e6).astype(np.float32).reshape(-1, 1, 2)
    out = cv2.remap(flow, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=(np.nan, np.nan))
    return out.reshape(-1, 2).astype(np.float64)


@dataclass(frozen=True)
class Correspondences:
    """Sampled correspondences, each image in its own full-resolution pixels.

    x1_px, x2_px (N, 2): all samples (x2 NaN where undefined); keep (N,) bool: passed the flow
    tests; rejected: reason -> count; fb_error_px (N,): forward-backward error (image-1 px).
    cov1_px, cov2_px (N, 2, 2): unit-sigma covariance shapes of x1 and x2 (noise.py): the
    covariance in pixels is sigma_px**2 * cov, one sigma_px per pair.  guidance: the Guidance
    used (H maps image-1 to image-2 pixels).  timing_s: seconds per sub-stage.
    """

    x1_px: np.ndarray
    x2_px: np.ndarray
    keep: np.ndarray
    rejected: dict
    fb_error_px: np.ndarray
    cov1_px: "np.ndarray | None" = None
    cov2_px: "np.ndarray | None" = None
    guidance: "Guidance | None" = None
    timing_s: dict = field(default_factory=dict)


def _check(name, value, allowed):
    if value not in allowed:
        raise InputError(f"{name} must be one of {list(allowed)}, got {value!r}")


def _reduce(grey, s):
    """grey reduced by the factor s (< 1) with area averaging: exact 2x2 halvings while the
    sides are even (OpenCV's fast integer path: 6000 x 4000 -> 1536 x 1024 in ~15 ms instead
    of ~60 ms), then one INTER_AREA step."""
    import cv2
    h, w = grey.shape
    size = (max(1, round(w * s)), max(1, round(h * s)))
    out = grey
    while (out.shape[1] >= 2 * size[0] and out.shape[0] >= 2 * size[1]
           and out.shape[0] % 2 == 0 and out.shape[1] % 2 == 0):     # exact halvings only
        out = cv2.resize(out, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    return cv2.resize(out, size, interpolation=cv2.INTER_AREA)


def find_correspondences(grey1: np.ndarray, grey2: np.ndarray, grid: tuple = (32, 32),
                         method: str = "dis", preset: str = "medium",
                         max_side: int | None = None,
                         fb_threshold_px: float = 1.0, guidance: str = "homography",
                         sampling: str = "texture", subpixel: str = "none",
                         fb_check: str = "lk", guidance_side: int = 640,
                         noise_window: int = 21, seed: int = 0,
                         points1_px: np.ndarray | None = None) -> Correspondences:
    """Correspondences from image 1 (H1, W1) to image 2 (H2, W2), uint8 grey; sizes may differ.

    0. with max_side, both images are first reduced by the same factor (longest side of
       image 1 = max_side); everything below runs at that flow resolution and the results
       are mapped back to full-size pixels.
    1. guidance "homography": SIFT + MAGSAC++ homography H on images reduced to guidance_side
       (guidance.py); image 2 is resampled on image 1's grid through H (through the size ratio
       alone for "none", a no-op for equal sizes: today's plain flow).
    2. samples: one per cell of grid (columns, rows): "texture" = largest min-eigenvalue of
       the structure tensor in the cell's centre, "grid" = the paper's cell centres.
    3. dense flow image 1 -> aligned image 2, sampled bilinearly; subpixel "lk" re-tracks
       each sample with LK at full size (measured no gain: bench/README.md; off by default).
    4. forward-backward at the samples: fb_check "lk" tracks each target back with sparse LK;
       "dense" computes the backward dense flow (today's check, twice the flow time).
       Rejected beyond fb_threshold_px, or when the target falls outside image 2.
    5. x2 = H (x1 + flow), in image 2's pixels; noise shapes from structure tensors over
       noise_window x noise_window (noise.py).  -> Correspondences.
    points1_px (M, 2) or None: pixels of image 1 to sample instead: in each grid cell that
    holds some, the one nearest the cell's own sample replaces it (linked.with_given_points).
    """
    _check("guidance", guidance, GUIDANCE_MODES)
    _check("sampling", sampling, SAMPLING_MODES)
    _check("subpixel", subpixel, SUBPIXEL_MODES)
    _check("fb_check", fb_check, FB_MODES)
    if grey1.ndim != 2 or grey2.ndim != 2:
        raise InputError(f"grey images expected, got shapes {grey1.shape} and {grey2.shape}")
    t = {}
    t0 = time.perf_counter()
    h, w = grey1.shape
    h2, w2 = grey2.shape
    # flow resolution: both images reduced by the same factor, image 2 warped at that size
    s = max_side / max(h, w) if max_side and max(h, w) > max_side else 1.0
    g1, r2 = (grey1, grey2) if s == 1.0 else (_reduce(grey1, s), _reduce(grey2, s))
    if min(g1.shape + r2.shape) < MIN_SIDE:        # DIS crashes on images a few dozen px high
        raise InputError(f"--max-side {max_side} reduces the {w}x{h} and {w2}x{h2} images to "
                         f"{g1.shape[1]}x{g1.shape[0]} and {r2.shape[1]}x{r2.shape[0]}; the flow "
                         f"needs at least {MIN_SIDE} px per side")
    A1 = scale_matrix(g1.shape[1] / w, g1.shape[0] / h)      # full -> flow-resolution pixels
    A2 = scale_matrix(r2.shape[1] / w2, r2.shape[0] / h2)
    if guidance == "homography":                             # SIFT on the reduced copies
        gr = guidance_homography(g1, r2, guidance_side, seed=seed)
        back1, back2 = np.linalg.inv(A1), np.linalg.inv(A2)  # its H and points at full size
        guide = replace(gr, H=back2 @ gr.H @ A1, **({} if gr.points1_px is None else dict(
            points1_px=apply_homography(back1, gr.points1_px),
            points2_px=apply_homography(back2, gr.points2_px))))
    else:
        guide = Guidance(size_homography(grey1.shape, grey2.shape), "scale", 0, 0)
    Hr = A2 @ guide.H @ np.linalg.inv(A1)                    # flow-res image 1 -> image 2
    identity = np.allclose(Hr, np.eye(3), atol=1e-12)
    g2 = r2 if identity else warp_to_image1(r2, Hr, g1.shape)
    t["guidance"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if sampling == "grid":
        p1 = apply_homography(A1, grid_points(w, h, grid))   # full-size cell centres
    else:
        p1 = textured_points(g1, grid)
    if points1_px is not None:
        p1 = with_given_points(p1, apply_homography(A1, np.asarray(points1_px, float)),
                               (g1.shape[1], g1.shape[0]), grid)
    t["sampling"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    f = sample(compute_flow(g1, g2, method, preset), p1)
    q = p1 + f                                               # target, aligned flow-res frame
    t["flow"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if fb_check == "dense":
        fb = np.linalg.norm(f + sample(compute_flow(g2, g1, method, preset), q), axis=1) / s
    else:
        fb = np.linalg.norm(lk_track(g2, g1, q, p1) - p1, axis=1) / s
    x1 = apply_homography(np.linalg.inv(A1), p1)
    if subpixel == "lk":                                     # LK at full size from the flow
        a2 = grey2 if np.allclose(guide.H, np.eye(3), atol=1e-12) else warp_to_image1(
            grey2, guide.H, grey1.shape)
        x2 = apply_homography(guide.H, lk_track(grey1, a2, x1, apply_homography(
            np.linalg.inv(A1), q)))
    else:
        x2 = apply_homography(np.linalg.inv(A2) @ Hr, q)
    t["forward_backward"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    inside = (np.isfinite(x2).all(1) & (x2[:, 0] >= -0.5) & (x2[:, 0] <= w2 - 0.5)
              & (x2[:, 1] >= -0.5) & (x2[:, 1] <= h2 - 0.5))
    fb = np.where(np.isfinite(fb), fb, np.inf)
    consistent = inside & (fb <= fb_threshold_px)
    rejected = {"out_of_image": int((~inside).sum()),
                "forward_backward": int((inside & ~consistent).sum())}
    x2 = np.where(inside[:, None], x2, np.nan)
    # structure tensors where the flow matched (flow resolution), shapes in full-size pixels
    cov1, cov2 = covariance_shapes(g1, p1, r2, apply_homography(A2, x2), consistent,
                                   noise_window, (A1[0, 0], A1[1, 1]), (A2[0, 0], A2[1, 1]))
    t["noise"] = time.perf_counter() - t0
    return Correspondences(x1_px=x1, x2_px=x2, keep=consistent, rejected=rejected,
                           fb_error_px=np.where(inside, fb, np.nan), cov1_px=cov1, cov2_px=cov2,
                           guidance=guide, timing_s=t)

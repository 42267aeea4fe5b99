"""Dense optical flow (OpenCV DIS or Farneback) on a guided (pre-aligned) pair, sampled once per
grid cell, with forward-backward and out-of-image rejection and a per-point noise shape.
Flow arrays are (H, W, 2) with [..., 0] = dx, in pixels."""

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..calibration.images import MIN_SIDE, reduce_to
from .guidance import GUIDANCE_MODES, Guidance, apply_homography, scale_matrix, texture_box
from .guided import guide_and_track
from .sparse import SPARSE_FOLLOWED, SPARSE_MODES, sift_tracks
from .interpolated import sample_field as sample
from .noise import covariance_shapes
from .linked import with_given_points
from .sampling import SAMPLING_MODES, grid_points, spread_points, textured_points
from .silhouette import background_mask, window_touches
from .subpixel import lk_track

DIS_PRESETS = {"ultrafast": 0, "fast": 1, "medium": 2}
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


@dataclass(frozen=True)
class Correspondences:
    """Sampled correspondences, each image in its own full-resolution pixels.

    x1_px, x2_px (N, 2): all samples (x2 NaN where undefined); keep (N,) bool: passed the flow
    tests; rejected: reason -> count; fb_error_px (N,): forward-backward error (image-1 px).
    cov1_px, cov2_px (N, 2, 2): unit-sigma covariance shapes of x1 and x2 (noise.py): the
    covariance in pixels is sigma_px**2 * cov, one sigma_px per pair.  guidance: the Guidance
    used (H maps image-1 to image-2 pixels), which kind, why, and the SIFT matches.
    timing_s: seconds per sub-stage.  reason (N,) str: "" for the kept samples, else
    "out_of_image" or "forward_backward" (why the flow could not follow there) or
    "silhouette" (followed, but its window reaches textureless background: silhouette.py).
    source (N,) str: "flow" (a sample of the dense flow) or "sift" (a guidance match
    re-tracked by LK, sparse.py), the "sift" ones last.
    """

    x1_px: np.ndarray
    x2_px: np.ndarray
    keep: np.ndarray
    rejected: dict
    fb_error_px: np.ndarray
    cov1_px: np.ndarray
    cov2_px: np.ndarray
    guidance: "Guidance | None" = None
    timing_s: dict = field(default_factory=dict)
    reason: "np.ndarray | None" = None
    source: "np.ndarray | None" = None


def _check_modes(guidance, sampling, fb_check, sparse):
    for name, value, allowed in (("guidance", guidance, GUIDANCE_MODES),
                                 ("sampling", sampling, SAMPLING_MODES),
                                 ("fb_check", fb_check, FB_MODES),
                                 ("sparse", sparse, SPARSE_MODES)):
        if value not in allowed:
            raise InputError(f"{name} must be one of {list(allowed)}, got {value!r}")


def _reduce(grey, s):
    """grey reduced by the factor s (< 1) with area averaging (calibration.images.reduce_to:
    exact 2x2 halvings while the sides are even, then one INTER_AREA step)."""
    h, w = grey.shape
    return reduce_to(grey, (max(1, round(w * s)), max(1, round(h * s))))


def _flow_images(grey1, grey2, max_side):
    """Both images reduced by the same factor s (longest side of image 1 = max_side).
    -> (g1, r2, A1, A2 (3, 3) full -> flow-resolution pixels, s)."""
    h, w = grey1.shape
    h2, w2 = grey2.shape
    s = max_side / max(h, w) if max_side and max(h, w) > max_side else 1.0
    g1, r2 = (grey1, grey2) if s == 1.0 else (_reduce(grey1, s), _reduce(grey2, s))
    if min(g1.shape + r2.shape) < MIN_SIDE:        # DIS crashes on images a few dozen px high
        raise InputError(f"--max-side {max_side} reduces the {w}x{h} and {w2}x{h2} images to "
                         f"{g1.shape[1]}x{g1.shape[0]} and {r2.shape[1]}x{r2.shape[0]}; the flow "
                         f"needs at least {MIN_SIDE} px per side")
    return (g1, r2, scale_matrix(g1.shape[1] / w, g1.shape[0] / h),
            scale_matrix(r2.shape[1] / w2, r2.shape[0] / h2), s)


def _samples(g1, A1, full_shape, grid, sampling, points1_px, all_over):
    """Sample positions (N, 2) in flow-resolution pixels of image 1: the budget of
    grid[0] * grid[1] by `sampling`, then the given full-size points1_px (M, 2), if any.
    all_over: image 1 is textured all over (its texture box is the whole image)."""
    h, w = full_shape
    per_cell = sampling in ("grid", "texture") or all_over
    if sampling == "grid":
        p1 = apply_homography(A1, grid_points(w, h, grid))   # full-size cell centres
    elif per_cell:
        p1 = textured_points(g1, grid)       # "spread" on an image textured all over
    else:
        p1 = spread_points(g1, grid[0] * grid[1])
    if points1_px is not None and len(points1_px):
        given = apply_homography(A1, np.asarray(points1_px, float))
        # one sample per cell stays one per cell (the residuals' correlation is measured on
        # that grid, noise.correlation_inflation): in each cell that holds given points, the
        # one nearest the cell's own sample replaces it; spread samples take them all, last
        p1 = (with_given_points(p1, given, (g1.shape[1], g1.shape[0]), grid) if per_cell
              else np.concatenate([p1, given]))
    return p1


def _inside(x, shape):
    """(N,) bool: the points x (N, 2) px are finite and inside an image of shape (h, w)
    (pixel centres at integers, so the edges are at -0.5 and w - 0.5)."""
    h, w = shape
    return (np.isfinite(x).all(1) & (x[:, 0] >= -0.5) & (x[:, 0] <= w - 0.5)
            & (x[:, 1] >= -0.5) & (x[:, 1] <= h - 0.5))


def _tracker(g1, p1, method, preset, fb_check, s, r2_shape, fb_threshold_px):
    """The Tracker of guided.py: dense flow g1 -> aligned image 2 sampled at p1, mapped into
    image 2 by to2, with the forward-backward error in full-size image-1 pixels."""
    def track(g2, to2):
        f = sample(compute_flow(g1, g2, method, preset), p1)
        q = p1 + f                                               # target, aligned frame
        if fb_check == "dense":
            fb = np.linalg.norm(f + sample(compute_flow(g2, g1, method, preset), q), axis=1)
        else:
            fb = np.linalg.norm(lk_track(g2, g1, q, p1) - p1, axis=1)
        x2 = to2(q)
        inside = _inside(x2, r2_shape)
        fb = np.where(np.isfinite(fb), fb / s, np.inf)
        return np.where(inside[:, None], x2, np.nan), fb, inside & (fb <= fb_threshold_px)
    return track


def _join_sparse(sparse, g1, r2, A1, A2, guide, p1, q2, fb, consistent, s, fb_threshold_px,
                 grid):
    """With sparse "always", or "auto" where the flow followed under SPARSE_FOLLOWED of the
    budget: the guidance's F-inlier SIFT matches re-tracked by LK (sparse.py) appended to the
    flow's samples (all flow-resolution px).  -> (p1, q2, fb, consistent), longer."""
    few = consistent.sum() < SPARSE_FOLLOWED * grid[0] * grid[1]
    if not (sparse == "always" or sparse == "auto" and few):
        return p1, q2, fb, consistent
    if guide.sift1_px is None or not guide.sift_inliers.any():
        return p1, q2, fb, consistent
    inl = guide.sift_inliers
    m1 = apply_homography(A1, guide.sift1_px[inl])
    m2 = apply_homography(A2, guide.sift2_px[inl])
    spacing = 0.25 * np.sqrt(g1.shape[0] * g1.shape[1] / (grid[0] * grid[1]))
    Hr = A2 @ guide.H @ np.linalg.inv(A1) if guide.kind == "homography" else None
    a, b, e = sift_tracks(g1, r2, m1, m2, p1[consistent], spacing, s, fb_threshold_px, Hr)
    inside = _inside(b, r2.shape)
    b = np.where(inside[:, None], b, np.nan)
    return (np.concatenate([p1, a]), np.concatenate([q2, b]), np.concatenate([fb, e]),
            np.concatenate([consistent, inside & (e <= fb_threshold_px)]))


def find_correspondences(grey1: np.ndarray, grey2: np.ndarray, grid: tuple = (32, 32),
                         method: str = "dis", preset: str = "medium",
                         max_side: int | None = None,
                         fb_threshold_px: float = 1.0, guidance: str = "auto",
                         sampling: str = "spread",
                         fb_check: str = "lk", guidance_side: int = 640,
                         noise_window: int = 21, seed: int = 0,
                         points1_px: "np.ndarray | None" = None,
                         sparse: str = "auto", silhouette: bool = False) -> Correspondences:
    """Correspondences from image 1 (H1, W1) to image 2 (H2, W2), uint8 grey; sizes may differ.

    0. with max_side, both images are first reduced by the same factor (longest side of
       image 1 = max_side); everything below runs at that flow resolution and the results
       are mapped back to full-size pixels.
    1. samples: the budget grid[0] * grid[1] placed by `sampling`: "spread" = where the
       structure tensor's min-eigenvalue is largest, spread out by non-maximum suppression
       over the whole image (sampling.spread_points), or "texture" where the image is
       textured all over (guidance.texture_box is the whole image: there one sample per cell
       measured better on fountain-P11, bench/README.md); "texture" = one per cell of grid
       (columns, rows) at its most textured pixel; "grid" = the paper's cell centres.  Then
       points1_px (M, 2) full-size image-1 pixels, if given (linked tracks): with one sample
       per cell, each cell's given point nearest its sample replaces it
       (linked.with_given_points); with spread samples they are the last M samples.
    2. guidance (guided.py): SIFT on images reduced to guidance_side; "homography" pre-aligns
       image 2 by one MAGSAC++ homography, "interpolated" by a dense map interpolated from the
       fundamental matrix's inlier matches, "auto" tries the homography and adds the map
       where the flow follows under guided.AUTO_FOLLOWED (1/4) of the budget, "none" only
       the size ratio (plain flow).
    3. dense flow image 1 -> aligned image 2, sampled bilinearly; forward-backward at the
       samples: fb_check "lk" tracks each target back with sparse LK, "dense" computes the
       backward dense flow.  Rejected beyond fb_threshold_px, or outside image 2.
    4. sparse "always", or "auto" where the flow followed under sparse.SPARSE_FOLLOWED (1/4)
       of the budget: the guidance's fundamental-matrix SIFT inliers, re-tracked by LK in the
       homography-aligned frame, join as samples of their own (source "sift", sparse.py).
    5. silhouette, where image 1 is not textured all over: samples whose noise_window window
       reaches textureless background in either image dropped, reason "silhouette".
    6. noise shapes from structure tensors over noise_window x noise_window (noise.py).
    -> Correspondences (reason per sample; guidance with the SIFT matches)."""
    _check_modes(guidance, sampling, fb_check, sparse)
    if grey1.ndim != 2 or grey2.ndim != 2:
        raise InputError(f"grey images expected, got shapes {grey1.shape} and {grey2.shape}")
    t, t0 = {}, time.perf_counter()
    g1, r2, A1, A2, s = _flow_images(grey1, grey2, max_side)
    all_over = texture_box(g1) == (0, 0, g1.shape[1], g1.shape[0])
    p1 = _samples(g1, A1, grey1.shape, grid, sampling, points1_px, all_over)
    t["sampling"] = time.perf_counter() - t0
    track = _tracker(g1, p1, method, preset, fb_check, s, r2.shape, fb_threshold_px)
    guide, q2, fb, consistent = guide_and_track(
        g1, r2, A1, A2, (grey1.shape, grey2.shape), guidance, track, guidance_side, seed, t,
        grid[0] * grid[1])
    t0, n_flow = time.perf_counter(), len(p1)
    p1, q2, fb, consistent = _join_sparse(sparse, g1, r2, A1, A2, guide, p1, q2, fb, consistent,
                                          s, fb_threshold_px, grid)
    t["sparse"], t0 = time.perf_counter() - t0, time.perf_counter()
    contour = _on_silhouette(g1, r2, p1, q2, consistent, noise_window // 2,
                             silhouette and not all_over)
    t["silhouette"], t0 = time.perf_counter() - t0, time.perf_counter()
    c = _assemble(g1, r2, A1, A2, guide, p1, q2, fb, consistent & ~contour, n_flow,
                  noise_window, contour)
    return replace(c, timing_s={**t, "noise": time.perf_counter() - t0})


def _on_silhouette(g1, r2, p1, q2, consistent, radius, on):
    """(N,) bool: the consistent samples whose (2 radius + 1)^2 window at p1 in g1 or at q2 in
    r2 (N, 2, flow-resolution px) reaches textureless background (silhouette.py); none
    unless `on`."""
    if not on:
        return np.zeros(len(p1), bool)
    return consistent & (window_touches(background_mask(g1), p1, radius)
                         | window_touches(background_mask(r2), q2, radius))


def _assemble(g1, r2, A1, A2, guide, p1, q2, fb, consistent, n_flow, noise_window, contour):
    """Samples (flow-resolution px) -> Correspondences in full-size pixels, with reasons,
    sources and noise shapes; contour (N,) bool: the flow followed them, but on a silhouette."""
    x1 = apply_homography(np.linalg.inv(A1), p1)
    x2 = apply_homography(np.linalg.inv(A2), q2)
    inside = np.isfinite(x2).all(1)
    reason = np.where(consistent, "", np.where(contour, "silhouette", np.where(
        inside, "forward_backward", "out_of_image")))
    rejected = {"out_of_image": int((~inside).sum()),
                "forward_backward": int((inside & ~consistent & ~contour).sum()),
                "silhouette": int(contour.sum())}
    # structure tensors where the flow matched (flow resolution), shapes in full-size pixels
    cov1, cov2 = covariance_shapes(g1, p1, r2, q2, consistent, noise_window,
                                   (A1[0, 0], A1[1, 1]), (A2[0, 0], A2[1, 1]))
    return Correspondences(x1_px=x1, x2_px=x2, keep=consistent, rejected=rejected,
                           fb_error_px=np.where(inside, fb, np.nan), cov1_px=cov1, cov2_px=cov2,
                           guidance=guide, reason=reason.astype("<U16"),
                           source=np.where(np.arange(len(p1)) < n_flow, "flow", "sift"))

"""Decoding at the size the flow uses (issue 22, item 3).

The correspondence stage reduces both images to the flow resolution first (``max_side``: image
1's longest side, image 2 by the same factor) and works there alone; the full-size pixels are
needed only for the pixel units of the result.  So a pair is read at that resolution directly
(``load_image_reduced``: JPEG draft decoding, 1/2 to 1/8 of the size in the DCT, then the same
area reduction), the correspondences are found on the reduced images, and every result is
mapped back to full-size pixels: points through the grids' scale maps, the forward-backward
error and threshold by the factor, the noise shapes by the per-axis scales (renormalised as
correspondences.noise does), the guidance homography by conjugation.  On images already at the
flow size nothing changes.  Image 1's colours come from its decoded copy (at least the flow
size): the colour of the pixel the sample was found in.
"""

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .calibration.images import MIN_SIDE, image_size, load_image_reduced
from .correspondences import Correspondences, find_correspondences
from .correspondences.guidance import apply_homography, scale_matrix
from .errors import InputError


@dataclass(frozen=True)
class FlowPair:
    """Both images at the flow resolution.

    grey1 (h1, w1), grey2 (h2, w2) uint8; colour1 (H', W', 3) uint8 RGB: image 1 as decoded
    (between the flow size and the full size); size1, size2: the files' (width, height);
    scale: the reduction factor (1.0: full size).
    """

    grey1: np.ndarray
    grey2: np.ndarray
    colour1: np.ndarray
    size1: tuple[int, int]
    size2: tuple[int, int]
    scale: float

    def to_full(self, k: int) -> np.ndarray:
        """(3, 3) map from image k's flow-resolution pixels to its full-size pixels."""
        g, (w, h) = (self.grey1, self.size1) if k == 1 else (self.grey2, self.size2)
        return np.linalg.inv(scale_matrix(g.shape[1] / w, g.shape[0] / h))


def flow_scale(width: int, height: int, max_side: int | None) -> float:
    """The factor find_correspondences reduces an image of (width, height) by: max_side over
    the longest side when that is longer, else 1."""
    return max_side / max(width, height) if max_side and max(width, height) > max_side else 1.0


def read_pair(image1: str | Path, image2: str | Path, max_side: int | None,
              max_pixels: int, colour_side: int = 1024) -> FlowPair:
    """Both images at the flow resolution of ``max_side`` (image 2 by image 1's factor);
    image 1's colours at least ``colour_side`` px long (pipeline.OVERLAY_SIDE, flow.png).
    Raises ImageError as load_image does, InputError when max_side leaves a side below
    MIN_SIDE."""
    w1, h1 = image_size(image1, max_pixels)
    w2, h2 = image_size(image2, max_pixels)
    s = flow_scale(w1, h1, max_side)

    def size(w, h):
        return (max(1, round(w * s)), max(1, round(h * s))) if s != 1.0 else (w, h)
    (a1, b1), (a2, b2) = size(w1, h1), size(w2, h2)
    if min(a1, b1, a2, b2) < MIN_SIDE:          # before decoding (DIS crashes on such sizes)
        raise InputError(f"--max-side {max_side} reduces the {w1}x{h1} and {w2}x{h2} images to "
                         f"{a1}x{b1} and {a2}x{b2}; the flow needs at least {MIN_SIDE} px per side")
    g1, rgb1, size1 = load_image_reduced(image1, size(w1, h1), True, max_pixels, colour_side)
    g2, _, size2 = load_image_reduced(image2, size(w2, h2), False, max_pixels)
    return FlowPair(grey1=g1, grey2=g2, colour1=rgb1, size1=size1, size2=size2, scale=s)


def pair_correspondences(pair: FlowPair, fb_threshold_px: float = 1.0,
                         points1_px: np.ndarray | None = None, **kw) -> Correspondences:
    """find_correspondences on the reduced pair (``kw``: its options but max_side), in
    full-size pixels.  fb_threshold_px: in image 1's full-size pixels; points1_px (M, 2): the
    points of image 1 to sample (find_correspondences), in its full-size pixels."""
    s = pair.scale
    B1, B2 = pair.to_full(1), pair.to_full(2)
    if points1_px is not None and s != 1.0:
        points1_px = apply_homography(np.linalg.inv(B1), np.asarray(points1_px, float))
    c = find_correspondences(pair.grey1, pair.grey2, max_side=None,
                             fb_threshold_px=fb_threshold_px * s, points1_px=points1_px, **kw)
    if s == 1.0:
        return c
    g = c.guidance
    guide = g if g is None else replace(
        g, H=B2 @ g.H @ np.linalg.inv(B1), sift_scale=g.sift_scale * s,
        **({} if g.sift1_px is None else dict(sift1_px=apply_homography(B1, g.sift1_px),
                                               sift2_px=apply_homography(B2, g.sift2_px))))
    cov1, cov2 = _rescaled_shapes(c.cov1_px, c.cov2_px, c.keep, np.diag(B1)[:2], np.diag(B2)[:2])
    return replace(c, x1_px=apply_homography(B1, c.x1_px), x2_px=apply_homography(B2, c.x2_px),
                   fb_error_px=c.fb_error_px / s, cov1_px=cov1, cov2_px=cov2, guidance=guide)


def _rescaled_shapes(cov1, cov2, keep, b1, b2):
    """Unit-sigma shapes (N, 2, 2) of reduced pixels -> full-size pixels (b: full / reduced
    per axis), with correspondences.noise.covariance_shapes' normalisation: the median over
    kept points of (tr cov1 + tr cov2) / 4 is 1."""
    C1, C2 = cov1 * np.outer(b1, b1), cov2 * np.outer(b2, b2)
    sel = keep if keep.any() else np.ones(len(keep), bool)
    c = np.median(np.trace(C1[sel], axis1=1, axis2=2) + np.trace(C2[sel], axis1=1, axis2=2)) / 4
    return C1 / c, C2 / c


def colours_at(pair: FlowPair, x1_px: np.ndarray) -> np.ndarray:
    """(M, 3) uint8 RGB of image 1 at full-size pixels x1_px (M, 2): the decoded copy's pixel
    that holds each point."""
    h, w = pair.colour1.shape[:2]
    b = scale_matrix(w / pair.size1[0], h / pair.size1[1])
    xy = np.clip(np.round(apply_homography(b, x1_px)).astype(int), 0, [w - 1, h - 1])
    return pair.colour1[xy[:, 1], xy[:, 0]]


def overlay_image(pair: FlowPair, max_side: int) -> tuple[np.ndarray, float]:
    """Image 1's colours reduced to at most max_side px (INTER_AREA), for flow.png.
    -> (rgb (h, w, 3) uint8, its size over the full-size image's)."""
    import cv2
    rgb = pair.colour1
    s = min(1.0, max_side / max(rgb.shape[:2]))
    if s < 1.0:
        rgb = cv2.resize(rgb, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    return rgb, s * pair.colour1.shape[1] / pair.size1[0]


def check_grid(grid: tuple[int, int], width: int, height: int) -> None:
    """A sample grid must leave at least 4 px per cell: InputError otherwise."""
    if grid[0] * 4 > width or grid[1] * 4 > height:
        raise InputError(f"--grid {grid[0]}x{grid[1]} does not fit a {width}x{height} image "
                         f"(at most {width // 4}x{height // 4}: 4 px per cell)")

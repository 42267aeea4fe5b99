"""The cross-check's own correspondences: SIFT matches on the two grey images, independent of
the dense flow.  Pixels in the OpenCV convention (pixel centres at integer coordinates), each
image in its own full-size pixels, whatever size the features were extracted at."""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..correspondences import Guidance

#: Longest side the cross-check extracts SIFT at by default (bench/bench_crosscheck.py).
DEFAULT_SIDE = 1024
#: SIFT features per image by default.
DEFAULT_FEATURES = 4000
#: The guidance's SIFT budget (correspondences/guidance.py), recorded with its matches.
GUIDANCE_FEATURES = 2000
#: The check keeps only mutual nearest neighbours among the ratio test's matches: on a
#: chessboard's repeated pattern 75-85 % of the ratio test's matches were wrong and COLMAP's
#: pose 1.5-173 deg off (0.01-0.65 with mutual matches); on fountain-P11 mutual matching keeps
#: 90-95 % of the matches and 99 % of COLMAP's inliers, the check's error and sensitivity equal
#: or better (bench/README.md, bench_crosscheck.py).
MUTUAL = True


@dataclass(frozen=True)
class Matches:
    """Point matches that do not come from the flow.

    x1_px, x2_px (N, 2) float64: matched points in image 1's and image 2's full-size pixels;
    method: how they were made ("sift", "sift+mutual"); side_px: the longest side of image 1
    at extraction (the copy's size; the image's own size when not reduced); features: the
    per-image feature budget."""

    x1_px: np.ndarray
    x2_px: np.ndarray
    method: str
    side_px: int
    features: int

    def __post_init__(self):
        for name in ("x1_px", "x2_px"):
            a = getattr(self, name)
            if a.ndim != 2 or a.shape[1] != 2:
                raise InputError(f"Matches.{name} must have shape (N, 2), got {a.shape}")
        if len(self.x1_px) != len(self.x2_px):
            raise InputError(f"Matches hold {len(self.x1_px)} points of image 1 but "
                             f"{len(self.x2_px)} of image 2")

    def describe(self) -> str:
        """e.g. 'SIFT (ratio test) at 1024 px, 1873 matches'."""
        if not self.method.startswith("sift"):
            return f"{self.method} at {self.side_px} px, {len(self.x1_px)} matches"
        how = "ratio test, mutual" if "mutual" in self.method else "ratio test"
        return f"SIFT ({how}) at {self.side_px} px, {len(self.x1_px)} matches"


def _reduced(grey: np.ndarray, scale: float) -> np.ndarray:
    import cv2
    if scale >= 1.0:
        return grey
    h, w = grey.shape
    return cv2.resize(grey, (max(1, round(w * scale)), max(1, round(h * scale))),
                      interpolation=cv2.INTER_AREA)


def _to_full(pts: np.ndarray, reduced_shape: tuple, full_shape: tuple) -> np.ndarray:
    """Reduced-copy pixels (N, 2) -> full-size pixels: x + 0.5 = (x_r + 0.5) * W / W_r."""
    s = np.array([full_shape[1] / reduced_shape[1], full_shape[0] / reduced_shape[0]])
    return (pts + 0.5) * s - 0.5


def sift_matches(grey1: np.ndarray, grey2: np.ndarray, max_side: int | None = DEFAULT_SIDE,
                 features: int = DEFAULT_FEATURES, ratio: float = 0.8,
                 mutual: bool = MUTUAL, full_shapes: tuple | None = None) -> Matches:
    """SIFT matches between grey1 (H1, W1) and grey2 (H2, W2) uint8 (sizes may differ).

    Both images are reduced by the same factor so that image 1's longest side is max_side
    (None: full size; never enlarged); up to ``features`` SIFT features each; Lowe's ratio
    test at ``ratio``; with ``mutual``, only pairs that are also image 2's nearest neighbour in
    image 1.  full_shapes: ((H1, W1), (H2, W2)) of the full-size images when grey1, grey2 are
    reduced copies (None: they are full size).  -> Matches in full-size pixels (possibly empty).
    """
    from ..correspondences.guidance import ratio_matches
    if grey1.ndim != 2 or grey2.ndim != 2:
        raise InputError(f"grey images expected, got shapes {grey1.shape} and {grey2.shape}")
    s = 1.0 if not max_side else min(1.0, max_side / max(grey1.shape))
    r1, r2 = _reduced(grey1, s), _reduced(grey2, s)
    p1, p2 = ratio_matches(r1, r2, features, ratio, mutual)
    method, side = ("sift+mutual" if mutual else "sift"), int(max(r1.shape))
    f1, f2 = full_shapes or (grey1.shape, grey2.shape)
    return Matches(_to_full(p1, r1.shape, f1), _to_full(p2, r2.shape, f2),
                   method, side, int(features))


def matches_from_guidance(guidance: "Guidance | None", min_side: int, full_side: int,
                          mutual: bool = MUTUAL) -> Matches | None:
    """The guidance stage's ratio-test SIFT matches as Matches (full-size pixels; with
    ``mutual``, those that are mutual nearest neighbours), when it kept them and found them on
    copies of at least min_side px for image 1's full_side px (its sift_scale times
    full_side; a flow run at a reduced --max-side runs its guidance smaller); else None."""
    if guidance is None or guidance.sift1_px is None:
        return None
    side = int(round(guidance.sift_scale * full_side))
    if side < min_side:
        return None
    mutual = mutual and guidance.sift_mutual is not None
    keep = (np.asarray(guidance.sift_mutual, bool) if mutual
            else np.ones(len(guidance.sift1_px), bool))
    return Matches(np.asarray(guidance.sift1_px, float)[keep], np.asarray(guidance.sift2_px, float)[keep],
                   "sift+mutual" if mutual else "sift", side, GUIDANCE_FEATURES)

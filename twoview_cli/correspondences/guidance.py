"""Guidance for the dense flow: a global homography from sparse SIFT matches (ratio test,
MAGSAC++) on reduced images.  Image 2 is pre-aligned to image 1 with it, so the flow only has
to follow the residual parallax (issue 12: plain DIS loses track beyond ~3 fountain views).

All homographies map image-1 pixels to image-2 pixels, x2 ~ H @ [x1, 1], pixel centres at
integer coordinates (OpenCV)."""

from dataclasses import dataclass, field

import numpy as np

GUIDANCE_MODES = ("auto", "homography", "interpolated", "none")
#: A texture box over this share of the image is taken as the whole image.
WHOLE_IMAGE_SHARE = 0.8


@dataclass(frozen=True)
class Guidance:
    """What pre-aligned image 2 for the flow, as used.

    H (3, 3): image-1 pixels -> image-2 pixels (the global homography, also fitted when the
    interpolated map was used; the size ratio for kind "scale"); kind: "homography",
    "interpolated" (dense map from the SIFT matches, interpolated.py) or "scale" (the
    image-size ratio only); matches / inliers: SIFT matches after the ratio test / the
    homography's MAGSAC++ inliers.  requested: the mode asked for; fallback: why kind is not
    what was asked ("" when it is; for "auto" the evidence that decided); h_fraction: share of
    the fundamental matrix's inliers that the homography explains (NaN without matches);
    followed: {kind tried: samples that passed the flow's checks with it}.
    sift1_px, sift2_px (M, 2): the ratio-test SIFT matches in each image's full-size pixels,
    sift_inliers (M,) bool: those MAGSAC++ keeps for one fundamental matrix, sift_mutual (M,)
    bool: those that are mutual nearest neighbours (None when no SIFT ran): shared with
    whoever wants sparse matches of the pair (the cross-check takes the mutual); sift_scale:
    pixels of the copies SIFT ran on per full-size pixel of image 1 (0 without SIFT);
    mirror: the mirror test on the same features (mirror.MirrorEvidence; None without SIFT).
    """

    H: np.ndarray
    kind: str
    matches: int
    inliers: int
    requested: str = "homography"
    fallback: str = ""
    h_fraction: float = float("nan")
    followed: dict = field(default_factory=dict)
    sift1_px: "np.ndarray | None" = None
    sift2_px: "np.ndarray | None" = None
    sift_inliers: "np.ndarray | None" = None
    sift_mutual: "np.ndarray | None" = None
    sift_scale: float = 0.0
    mirror: "MirrorEvidence | None" = None

    def summary(self) -> dict:
        """The report's record of the guidance: what was asked, what was used and why."""
        return {"requested": self.requested, "used": self.kind, "fallback": self.fallback,
                "followed": dict(self.followed), "sift_matches": self.matches,
                "homography_inliers": self.inliers,
                "fundamental_inliers": None if self.sift_inliers is None
                else int(self.sift_inliers.sum()),
                "h_fraction": None if self.h_fraction != self.h_fraction
                else round(self.h_fraction, 4)}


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


@dataclass(frozen=True)
class SiftFeatures:
    """SIFT features of one image: pts (M, 2) float64 keypoint positions (OpenCV's pixels),
    desc (M, 128) float32 descriptors (OpenCV's layout, correspondences/mirror.py)."""

    pts: np.ndarray
    desc: np.ndarray


@dataclass(frozen=True)
class SiftMatches:
    """Ratio-test SIFT matches on reduced copies: r1, r2 uint8 the copies, A1, A2 (3, 3)
    input -> reduced pixels, p1, p2 (M, 2) the matches in the copies' pixels; f1, f2 the
    copies' features (None when not kept); mutual (M,) bool: which matches are also mutual
    nearest neighbours (None when not computed)."""

    r1: np.ndarray
    r2: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    f1: "SiftFeatures | None" = None
    f2: "SiftFeatures | None" = None
    mutual: "np.ndarray | None" = None


def texture_box(grey: np.ndarray, side: int = 256, quality: float = 0.01,
                margin: float = 0.05) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): the box of the image (H, W) that holds its texture, from the
    min-eigenvalue of a copy reduced to `side` px: the 1-99 % extent of the pixels above
    `quality` times the strongest, widened by `margin` of the image's size on each side.
    The whole image for a scene textured all over (a box over WHOLE_IMAGE_SHARE of it); the
    object for one on a black background."""
    import cv2
    r, A = _reduce(grey, side)
    lam = cv2.cornerMinEigenVal(r, 3)
    ys, xs = np.nonzero(lam > quality * lam.max()) if lam.max() > 0 else ([], [])
    h, w = grey.shape
    if len(xs) < 10:
        return 0, 0, w, h
    lo = (np.percentile(np.column_stack([xs, ys]), 1, axis=0) + 0.5) / A[0, 0]
    hi = (np.percentile(np.column_stack([xs, ys]), 99, axis=0) + 0.5) / A[0, 0]
    mx, my = margin * w, margin * h
    box = (int(max(0, lo[0] - mx)), int(max(0, lo[1] - my)),
           int(min(w, hi[0] + mx + 1)), int(min(h, hi[1] + my + 1)))
    if (box[2] - box[0]) * (box[3] - box[1]) > WHOLE_IMAGE_SHARE * w * h:
        return 0, 0, w, h                  # textured all over: SIFT sees the whole image
    return box


def _reduce_box(grey, max_side):
    """The image's texture box reduced to max_side: (copy, (3, 3) input -> copy pixels)."""
    x0, y0, x1, y1 = texture_box(grey)
    r, A = _reduce(np.ascontiguousarray(grey[y0:y1, x0:x1]), max_side)
    return r, A @ np.array([[1.0, 0, -x0], [0, 1, -y0], [0, 0, 1]])


def sift_matches(grey1: np.ndarray, grey2: np.ndarray, max_side: int = 640,
                 ratio: float = 0.8, n_features: int = 2000) -> SiftMatches:
    """SIFT (n_features) on each image's texture box (texture_box) reduced to max_side,
    Lowe's ratio test: an object filling a fifth of the frame is seen at five times the
    pixels of the whole image at max_side.  grey1 (H1, W1), grey2 (H2, W2) uint8, sizes may
    differ.  -> SiftMatches (with the features, for the mirror test)."""
    r1, A1 = _reduce_box(grey1, max_side)
    r2, A2 = _reduce_box(grey2, max_side)
    f1, f2 = sift_pair(r1, r2, n_features)
    i, j, mutual = ratio_mutual_pairs(f1.desc, f2.desc, ratio)
    return SiftMatches(r1, r2, A1, A2, f1.pts[i], f2.pts[j], f1, f2, mutual)


def sift_pair(r1: np.ndarray, r2: np.ndarray, n_features: int) -> tuple[SiftFeatures, SiftFeatures]:
    """sift_features of r1 and r2, the second on a thread of its own (OpenCV releases the
    GIL) when OpenCV may use more than one (not in a batch worker given one thread): 0.21 s
    against 0.27 s one after the other for two 640 px copies on 2 cores; the same features."""
    import cv2
    if cv2.getNumThreads() <= 1:
        return sift_features(r1, n_features), sift_features(r2, n_features)
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(1) as pool:
        second = pool.submit(sift_features, r2, n_features)
        return sift_features(r1, n_features), second.result()


def sift_features(r: np.ndarray, n_features: int) -> SiftFeatures:
    """SIFT (n_features at most) on r (uint8 grey).  -> SiftFeatures (M = 0 without any)."""
    import cv2
    k, d = cv2.SIFT_create(nfeatures=int(n_features)).detectAndCompute(r, None)
    pts = np.float64([q.pt for q in k]).reshape(-1, 2)
    return SiftFeatures(pts, np.zeros((0, 128), np.float32) if d is None else d)


def ratio_pairs(d1: np.ndarray, d2: np.ndarray, ratio: float, mutual: bool = False,
                block: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force L2 matching of descriptors d1 (M1, D) to d2 (M2, D) with Lowe's ratio test
    at ``ratio`` (nearest over second-nearest distance); with ``mutual``, only pairs that are
    also d2's nearest neighbour in d1.  -> (i, j) (M,) int indices into d1 and d2 (empty
    with fewer than 2 each).  ratio_mutual_pairs gives both at once."""
    i, j, both = ratio_mutual_pairs(d1, d2, ratio, block)
    return (i[both], j[both]) if mutual else (i, j)


def ratio_mutual_pairs(d1: np.ndarray, d2: np.ndarray, ratio: float,
                       block: int = 1024) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ratio_pairs' matches (i, j) and which of them are mutual (M,) bool: d1[i] is also
    d2[j]'s nearest neighbour in d1 (a repeated pattern's wrong matches rarely are: bench/README.md,
    the chessboard renders; the same as OpenCV's crossCheck on the bundled pair, 490 of 525).
    Squared distances |a|^2 + |b|^2 - 2 a.b in float32, ``block`` rows of d1 at a time (one
    matrix product each: ~3x OpenCV's BFMatcher, the same matches); the columns' minima add
    nothing measurable (88.8 ms with and without them for 2000 x 2000, best of 5)."""
    none = np.zeros(0, int)
    if len(d1) < 2 or len(d2) < 2:
        return none, none, np.zeros(0, bool)
    a, b = np.asarray(d1, np.float32), np.asarray(d2, np.float32)
    bb = np.einsum("ij,ij->i", b, b)
    best, second = np.empty(len(a), np.float32), np.empty(len(a), np.float32)
    nn = np.empty(len(a), int)
    col_min = np.full(len(b), np.inf, np.float32)
    for s0 in range(0, len(a), block):
        blk = a[s0:s0 + block]
        D = np.einsum("ij,ij->i", blk, blk)[:, None] + bb[None] - 2.0 * (blk @ b.T)
        two = np.argpartition(D, 1, axis=1)[:, :2]
        dd = np.take_along_axis(D, two, 1)
        first = dd[:, 0] <= dd[:, 1]
        nn[s0:s0 + block] = np.where(first, two[:, 0], two[:, 1])
        best[s0:s0 + block] = np.where(first, dd[:, 0], dd[:, 1])
        second[s0:s0 + block] = np.where(first, dd[:, 1], dd[:, 0])
        np.minimum(col_min, D.min(axis=0), out=col_min)
    d_best, d_second = np.sqrt(np.maximum(best, 0)), np.sqrt(np.maximum(second, 0))
    i = np.nonzero(d_best < ratio * d_second)[0]
    # mutual: no row of d1 is nearer to d2[nn[i]] than d1[i] is (a tie counts as mutual)
    return i, nn[i], best[i] <= col_min[nn[i]]


def ratio_matches(r1: np.ndarray, r2: np.ndarray, n_features: int, ratio: float,
                  mutual: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """SIFT (n_features per image) on r1, r2 (uint8 grey), brute-force L2 matching with Lowe's
    ratio test at ``ratio``; with ``mutual``, only pairs that are also r2's nearest neighbour
    in r1.  -> (p1, p2) (M, 2) float64 in r1's and r2's pixels (M = 0 without features)."""
    f1, f2 = sift_pair(r1, r2, n_features)
    i, j = ratio_pairs(f1.desc, f2.desc, ratio, mutual)
    return f1.pts[i], f2.pts[j]


def fit_homography(m: SiftMatches, shape1: tuple, shape2: tuple, threshold_px: float = 6.0,
                   min_inliers: int = 15, seed: int = 0) -> tuple[Guidance, np.ndarray]:
    """Global homography of the matches (MAGSAC++ at threshold_px reduced pixels: generous,
    since a homography only approximates a 3-D scene and the flow absorbs the parallax), in the
    input images' pixels (shapes shape1, shape2).  Falls back to the size ratio (kind "scale")
    when fewer than min_inliers survive or the homography folds the image.
    -> (Guidance, (M,) bool inlier mask)."""
    fallback = size_homography(shape1, shape2)
    n = len(m.p1)
    if n < min_inliers:
        return Guidance(fallback, "scale", n, 0, fallback="too few SIFT matches"), np.zeros(n, bool)
    Hr, inl = magsac_homography(m.p1, m.p2, threshold_px, seed)
    if Hr is None or inl.sum() < min_inliers:
        return Guidance(fallback, "scale", n, int(inl.sum()), fallback="no homography"), inl
    H = np.linalg.inv(m.A2) @ Hr @ m.A1
    H = H / H[2, 2]
    if not _plausible(H, shape1, shape2):
        return Guidance(fallback, "scale", n, int(inl.sum()),
                        fallback="the homography folds the image"), inl
    return Guidance(H, "homography", n, int(inl.sum())), inl


def magsac_homography(p1: np.ndarray, p2: np.ndarray, threshold_px: float,
                      seed: int = 0) -> tuple["np.ndarray | None", np.ndarray]:
    """OpenCV's MAGSAC++ homography of the matches p1 -> p2 (N, 2) pixels (confidence 0.999,
    at most 2000 iterations, OpenCV's RNG seeded with seed).  -> (H (3, 3) or None, (N,) bool
    inliers)."""
    import cv2
    cv2.setRNGSeed(int(seed))
    H, mask = cv2.findHomography(p1, p2, cv2.USAC_MAGSAC, threshold_px, confidence=0.999,
                                 maxIters=2000)
    return H, np.zeros(len(p1), bool) if mask is None else mask.ravel().astype(bool)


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

"""Is image 2 a mirror image of image 1?  SIFT is not mirror-invariant, so image 1's features
are matched twice against image 2's: as extracted (direct) and with image 2's descriptors
mirrored (what SIFT would compute on image 2 flipped left-right).  On a real pair the mirrored
matches are few and scattered; on a mirrored pair they are the ones that one homography
explains, far more than the direct ones.  A vertical flip is a left-right flip turned by
180 degrees, which SIFT's orientation already absorbs, so one left-right mirror covers both.

The descriptors are mirrored by permuting their 128 bins, not by extracting again (a
brute-force match instead of a second SIFT).  Derivation, from OpenCV's calcSIFTDescriptor:
a sample at offset (j, i) from the keypoint (x right, y down) falls in the rotated cell
coordinates c = j cos t - i sin t, r = j sin t + i cos t, with t = 360 deg - kpt.angle (the
orientation, y up), and its gradient (dx, dy), dy = I(y - 1) - I(y + 1), in orientation bin
(atan2(dy, dx) - t) * 8 / 360; the bin is d[(4 r_bin + c_bin) * 8 + o].  A left-right mirror
sends j -> -j, dx -> -dx and the orientation t -> 180 deg - t (kpt.angle -> 180 deg -
kpt.angle): cos t -> -cos t, sin t -> sin t, so c -> c and r -> -r (the four rows of cells
reverse, the columns stay), and every gradient angle a -> 180 deg - a, so a - t -> -(a - t):
orientation bin o -> -o mod 8.  Bins sit at integer cell and orientation coordinates and the
trilinear weights follow the map, so the permutation is exact where the image's sampling is.
Keypoint positions: OpenCV finds features on the image doubled in size and reports pt = u / 2
for doubled pixel u, a quarter pixel from that pixel's centre in the image, so the mirror of
a feature at pt.x lies at pt.x' = w - 0.5 - pt.x.  Measured (bench/bench_mirror.py, 39 images;
tests/test_mirror.py): exact on the doubled octave (to OpenCV's rounding, 1/512 of the norm);
elsewhere the pyramid's decimation (every second pixel) is not mirror-symmetric: median <=
0.026, 90th percentile <= 0.11 of the norm, against >= 0.37 for the unpermuted descriptors.
"""

from dataclasses import dataclass

import numpy as np

from .guidance import SiftMatches, magsac_homography, ratio_pairs

#: d[:, MIRROR_PERMUTATION] is the descriptor of the mirrored patch (module docstring):
#: (row, column, orientation) -> (3 - row, column, -orientation mod 8).
MIRROR_PERMUTATION = np.arange(128).reshape(4, 4, 8)[::-1][:, :, (-np.arange(8)) % 8].reshape(-1)
#: MAGSAC++ threshold of both homographies, in pixels of the guidance's reduced copies (the
#: guidance homography's, guidance.fit_homography).
THRESHOLD_PX = 6.0


def mirrored_descriptors(desc: np.ndarray) -> np.ndarray:
    """SIFT descriptors (M, 128) (OpenCV's layout) of the left-right mirrored patches.
    -> (M, 128), same dtype."""
    return np.ascontiguousarray(desc[:, MIRROR_PERMUTATION])


def mirrored_points(pts: np.ndarray, width: int) -> np.ndarray:
    """Where SIFT on the left-right flipped image (width px) puts the features at pts (M, 2)
    (OpenCV's keypoint positions, module docstring: x' = width - 0.5 - x); their orientations
    go to 180 deg - angle.  -> (M, 2)."""
    out = np.array(pts, float, copy=True).reshape(-1, 2)
    out[:, 0] = width - 0.5 - out[:, 0]
    return out


@dataclass(frozen=True)
class MirrorEvidence:
    """direct_inliers: image 1's ratio-test matches to image 2 that one fundamental matrix
    explains (the guidance's, guided.F_THRESHOLD_PX); mirrored_matches: ratio-test matches to
    image 2's mirrored descriptors; mirrored_inliers: those one homography explains (MAGSAC++
    at THRESHOLD_PX)."""

    direct_inliers: int
    mirrored_matches: int
    mirrored_inliers: int

    def to_dict(self) -> dict:
        return {"direct_inliers": self.direct_inliers, "mirrored_matches": self.mirrored_matches,
                "mirrored_inliers": self.mirrored_inliers}


def homography_inliers(p1: np.ndarray, p2: np.ndarray, threshold_px: float = THRESHOLD_PX,
                       seed: int = 0) -> int:
    """MAGSAC++ homography inliers of the matches p1, p2 (N, 2) pixels (0 with fewer than 5:
    four points always fit one)."""
    if len(p1) < 5:
        return 0
    H, inliers = magsac_homography(p1, p2, threshold_px, seed)
    return 0 if H is None else int(inliers.sum())


def mirror_evidence(m: SiftMatches, direct_inliers: int, ratio: float = 0.8,
                    seed: int = 0) -> MirrorEvidence:
    """The mirror test on the guidance's SIFT (m: sift_matches' output, with its features;
    direct_inliers: its matches' fundamental-matrix inliers): image 1's descriptors matched to
    image 2's mirrored ones with the ratio test at ``ratio``, and the homography inliers among
    them, image 2's points mirrored too (MAGSAC++ takes no homography that reverses
    orientation: its samples must keep theirs).  -> MirrorEvidence."""
    f1, f2 = m.f1, m.f2
    i, j = ratio_pairs(f1.desc, mirrored_descriptors(f2.desc), ratio)
    q2 = mirrored_points(f2.pts[j], m.r2.shape[1])
    return MirrorEvidence(direct_inliers=int(direct_inliers), mirrored_matches=len(i),
                          mirrored_inliers=homography_inliers(f1.pts[i], q2, seed=seed))

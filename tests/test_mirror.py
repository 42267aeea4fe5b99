"""correspondences/mirror.py: SIFT descriptors mirrored by permuting their bins agree with SIFT
computed on the flipped image; the mirror test on real images; the numpy ratio-test matcher
(guidance.ratio_pairs) against OpenCV's BFMatcher.

The tolerances come from the agreement measured on 39 images (bench/bench_mirror.py: the 11 of
fountain-P11, the 25 chessboard views, two of grail, one of Sony; reduced to 640 px as the
guidance does):
* features of the doubled octave agree to OpenCV's rounding: its descriptors are integers at
  norm 512 (SIFT_INT_DESCR_FCTR), measured max 1.96e-3 = 1/512 of the norm; allowed 4/512;
* over all octaves the pyramid's decimation (every second pixel) is not mirror-symmetric:
  measured median <= 0.026, 90th percentile <= 0.109 of the norm, allowed 0.05 and 0.15; the
  unpermuted descriptors are >= 0.37 away (median), so the permutation is what agrees;
* the permuted descriptor's nearest neighbour among the flipped image's is its own mirror for
  >= 0.947 of the features (chessboards: repeated corners; >= 0.997 on the others), allowed 0.9;
* SIFT detects the flipped image's features at x' = w - 0.5 - x within 0.01 px for >= 0.54 of
  them (0 at w - 1 - x), allowed 0.4.
"""

from pathlib import Path

import cv2
import numpy as np
import pytest

from twoview_cli.correspondences.guidance import (_reduce, ratio_pairs, sift_features,
                                                  sift_matches)
from twoview_cli.correspondences.interpolated import fundamental_inliers
from twoview_cli.correspondences.mirror import (MIRROR_PERMUTATION, mirror_evidence,
                                                mirrored_descriptors, mirrored_points)
from twoview_cli.overlap import OverlapOptions, is_mirrored

from mirror_check import descriptors_on_flip

ROOT = Path(__file__).resolve().parents[1]
IMAGES = [ROOT / "samples" / "fountain-P11" / "0004.jpg", ROOT / "samples" / "fountain-P11" / "0006.jpg",
          ROOT / "calib" / "chessboard" / "left01.jpg", ROOT / "calib" / "chessboard" / "left04.jpg"]


def _reduced(path):
    return _reduce(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE), 640)[0]


def _octave(kp):
    o = kp.octave & 255
    return o - 256 if o > 127 else o


class TestMirroredDescriptors:
    def test_permutation_is_an_involution(self):
        assert sorted(MIRROR_PERMUTATION) == list(range(128))
        assert np.array_equal(MIRROR_PERMUTATION[MIRROR_PERMUTATION], np.arange(128))
        d = np.random.default_rng(0).random((5, 128)).astype(np.float32)
        assert np.array_equal(mirrored_descriptors(mirrored_descriptors(d)), d)

    @pytest.mark.parametrize("path", IMAGES, ids=lambda p: p.name)
    def test_agree_with_sift_on_the_flipped_image(self, path):
        k, d, dm = descriptors_on_flip(_reduced(path))
        norm = np.linalg.norm(d, axis=1)
        err = np.linalg.norm(mirrored_descriptors(d) - dm, axis=1) / norm
        doubled = np.array([_octave(p) == -1 for p in k])
        assert doubled.sum() > 50
        assert err[doubled].max() <= 4 / 512
        assert np.median(err) <= 0.05 and np.percentile(err, 90) <= 0.15
        assert np.median(np.linalg.norm(d - dm, axis=1) / norm) >= 0.3

    @pytest.mark.parametrize("path", IMAGES, ids=lambda p: p.name)
    def test_nearest_neighbour_is_the_mirror(self, path):
        _, d, dm = descriptors_on_flip(_reduced(path))
        i, j = ratio_pairs(mirrored_descriptors(d), dm, ratio=1.0)
        nn = np.full(len(d), -1)
        nn[i] = j
        assert np.mean(nn == np.arange(len(d))) >= 0.9

    @pytest.mark.parametrize("path", IMAGES[::2], ids=lambda p: p.name)
    def test_mirrored_points_are_where_sift_finds_them(self, path):
        r = _reduced(path)
        f, g = sift_features(r, 2000), sift_features(np.ascontiguousarray(r[:, ::-1]), 2000)
        q = mirrored_points(f.pts, r.shape[1])
        gap = np.sqrt(((q[:, None] - g.pts[None]) ** 2).sum(-1)).min(1)
        assert np.mean(gap < 0.01) >= 0.4
        assert np.allclose(mirrored_points(q, r.shape[1]), f.pts)


class TestMirrorEvidence:
    """The test on the guidance's SIFT of real images (full pipeline: tests/test_overlap.py)."""

    def _evidence(self, g1, g2):
        m = sift_matches(g1, g2, 640)
        return mirror_evidence(m, int(fundamental_inliers(m.p1, m.p2, 1.0).sum()))

    @pytest.mark.parametrize("code", [1, 0, -1], ids=["left-right", "upside down", "both"])
    def test_a_flipped_image_is_mirrored_unless_turned(self, code):
        """A left-right flip and an upside-down one (a left-right flip turned by 180 deg, which
        SIFT absorbs) are mirrors; flipping both ways is a 180 deg turn, not a mirror."""
        g = cv2.imread(str(IMAGES[0]), cv2.IMREAD_GRAYSCALE)
        ev = self._evidence(g, cv2.flip(g, code))
        if code == -1:
            assert not is_mirrored(ev) and ev.direct_inliers > 3 * ev.mirrored_inliers
        else:
            assert is_mirrored(ev) and ev.mirrored_inliers > 0.5 * ev.mirrored_matches

    def test_a_real_pair_is_not(self):
        g1, g2 = (cv2.imread(str(ROOT / "samples" / "fountain-P11" / n), cv2.IMREAD_GRAYSCALE)
                  for n in ("0004.jpg", "0005.jpg"))
        ev = self._evidence(g1, g2)
        assert not is_mirrored(ev)
        assert ev.direct_inliers > OverlapOptions().mirror_ratio * ev.mirrored_inliers


class TestRatioPairs:
    @pytest.mark.parametrize("mutual", [False, True])
    def test_same_matches_as_opencv(self, mutual):
        """The matrix-product matcher against cv2.BFMatcher's knnMatch (and match for the mutual
        check) on real descriptors: the same pairs (float32 rounding may swap a near-tie, allowed
        for 1 %; none did on 12 measured pairs)."""
        d1 = sift_features(_reduced(IMAGES[0]), 2000).desc
        d2 = sift_features(_reduced(IMAGES[1]), 2000).desc
        bf = cv2.BFMatcher(cv2.NORM_L2)
        good = [m[0] for m in bf.knnMatch(d1, d2, k=2) if m[0].distance < 0.8 * m[1].distance]
        if mutual:
            back = {m.queryIdx: m.trainIdx for m in bf.match(d2, d1)}
            good = [m for m in good if back.get(m.trainIdx) == m.queryIdx]
        ref = {(m.queryIdx, m.trainIdx) for m in good}
        i, j = ratio_pairs(d1, d2, 0.8, mutual, block=300)
        got = set(zip(i.tolist(), j.tolist()))
        assert len(ref) > 100 and len(ref ^ got) <= 0.01 * len(ref)

    def test_too_few_descriptors(self):
        i, j = ratio_pairs(np.zeros((1, 128), np.float32), np.zeros((5, 128), np.float32), 0.8)
        assert len(i) == len(j) == 0

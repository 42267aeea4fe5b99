"""The silhouette rule (correspondences/silhouette.py): background found where the gradient
energy is the noise's, samples whose structure-tensor window reaches it dropped with reason
"silhouette"; and the SIFT tracks by LK in the guidance-aligned frame (sparse.py)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from test_correspondences_objects import K, SIZE, relative, sampson_px
from twoview_cli.correspondences import find_correspondences
from twoview_cli.correspondences.guidance import apply_homography, fit_homography, sift_matches
from twoview_cli.correspondences.interpolated import fundamental_inliers
from twoview_cli.correspondences.silhouette import background_mask, noise_sigma, window_touches
from twoview_cli.correspondences.sparse import sift_tracks
from twoview_cli.correspondences.synthetic_turntable import turntable_views

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "fountain-P11"
#: The square's side and corner (px) in the 768 x 512 square-on-black images.
SIDE, X0, Y0 = 300, 200, 100
RADIUS = 10                                  # noise_window 21 // 2


def _grey(name):
    return cv2.resize(cv2.imread(str(SAMPLE / name), cv2.IMREAD_GRAYSCALE), SIZE,
                      interpolation=cv2.INTER_AREA)


@pytest.fixture(scope="module")
def square_pair():
    """A textured square (a fountain crop) on black with noise 2 grey levels, and the same
    scene 6 px right, 3 px down (both the square and its silhouette move: a pure shift)."""
    tex = cv2.imread(str(SAMPLE / "0005.jpg"), cv2.IMREAD_GRAYSCALE)[600:600 + SIDE, 900:900 + SIDE]
    rng = np.random.default_rng(3)
    out = []
    for dx, dy in ((0, 0), (6, 3)):
        img = np.zeros(SIZE[::-1], np.float64)
        img[Y0 + dy:Y0 + dy + SIDE, X0 + dx:X0 + dx + SIDE] = tex
        out.append(np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8))
    return out


def _edge_distance(x):
    """(N,) px from each point (N, 2) of image 1 to the square's outline (negative outside)."""
    return np.minimum.reduce([x[:, 0] - X0, X0 + SIDE - 1 - x[:, 0],
                              x[:, 1] - Y0, Y0 + SIDE - 1 - x[:, 1]])


class TestBackground:
    def test_noise_sigma_of_white_noise(self):
        """On pure noise (128 +- 3, N = 2e5 px) the robust estimate is within 5 %: the MAD's
        relative std there is ~1.7 / sqrt(N) ~ 0.4 %, the rest is 8-bit rounding."""
        rng = np.random.default_rng(0)
        img = np.clip(128 + rng.normal(0, 3.0, (400, 500)), 0, 255).astype(np.uint8)
        assert noise_sigma(img) == pytest.approx(3.0, rel=0.05)

    def test_black_is_background_and_the_texture_is_not(self, square_pair):
        m = background_mask(square_pair[0])
        # the black all round (noise clipped at 0, as a real black background's is)
        assert m[:Y0 - 10, :].mean() > 0.99 and m[:, :X0 - 10].mean() > 0.99
        assert not m[Y0 + 5:Y0 + SIDE - 5, X0 + 5:X0 + SIDE - 5].any()

    def test_a_real_view_has_hardly_any_background(self):
        assert background_mask(_grey("0005.jpg")).mean() < 0.02

    def test_window_touches_is_the_brute_force_window(self):
        rng = np.random.default_rng(1)
        mask = rng.random((60, 80)) < 0.002
        pts = np.column_stack([rng.uniform(-3, 82, 400), rng.uniform(-3, 62, 400)])
        pts[0] = np.nan
        got = window_touches(mask, pts, 4)
        for (x, y), g in zip(pts[1:], got[1:]):
            cx, cy = int(round(x)), int(round(y))
            win = mask[max(0, cy - 4):max(0, cy + 5), max(0, cx - 4):max(0, cx + 5)]
            assert g == win.any()
        assert not got[0]


class TestSilhouetteRule:
    def test_edge_samples_are_dropped_and_the_interior_kept(self, square_pair):
        g1, g2 = square_pair
        on = find_correspondences(g1, g2, grid=(30, 20), silhouette=True)
        off = find_correspondences(g1, g2, grid=(30, 20), silhouette=False)
        assert np.array_equal(on.x1_px, off.x1_px)                   # the same samples
        e = _edge_distance(on.x1_px)
        dropped = on.reason == "silhouette"
        assert dropped.sum() >= 5 and on.rejected["silhouette"] == dropped.sum()
        assert (e[dropped] <= RADIUS + 1).all()                       # all at the edge
        # none kept whose window reaches 3 px past the edge (the background starts within
        # 2 px of it: the central differences and the rounding of the window)
        assert not (on.keep & (e <= RADIUS - 3)).any()
        interior = e > RADIUS + 1
        assert np.array_equal(on.keep[interior], off.keep[interior])  # the interior untouched
        assert on.keep.sum() >= 30
        assert np.all(off.keep[dropped])                              # the flow had followed them

    def test_a_scene_textured_all_over_is_left_alone(self):
        """fountain-P11 is textured all over (its texture box is the whole image): a flat patch
        there is no background the object is seen against, and the rule does not run (it
        would drop 9 of the 743 samples kept on this pair, measured)."""
        g1, g2 = _grey("0004.jpg"), _grey("0005.jpg")
        on = find_correspondences(g1, g2, grid=(40, 30), silhouette=True)
        off = find_correspondences(g1, g2, grid=(40, 30), silhouette=False)
        assert on.rejected["silhouette"] == 0 and np.array_equal(on.keep, off.keep)


class TestAlignedSiftTracks:
    def test_tracks_in_the_aligned_frame_obey_the_true_geometry_better(self):
        """LK between image 1 and image 2 warped by the guidance homography (patches differ by
        the residual parallax only) against LK on image 2 itself (patches differ by the whole
        25-degree turn): the same matches, closer to the true epipolar lines."""
        img = cv2.imread(str(SAMPLE / "0004.jpg"), cv2.IMREAD_GRAYSCALE)
        tex = [np.ascontiguousarray(img[y:y + 300, x:x + 300])
               for x, y in ((100, 300), (600, 200), (900, 100), (300, 600), (1100, 600))]
        v1, v2 = turntable_views(tex, K, SIZE, 25.0, 2, seed=4)
        R, t = relative(v1, v2)
        m = sift_matches(v1.image, v2.image, 640)
        g, _ = fit_homography(m, v1.image.shape, v2.image.shape)
        assert g.kind == "homography"
        inl = fundamental_inliers(m.p1, m.p2, 1.0, 0)
        p1 = apply_homography(np.linalg.inv(m.A1), m.p1[inl])
        p2 = apply_homography(np.linalg.inv(m.A2), m.p2[inl])
        err = []
        for Hr in (None, g.H):
            a, b, fb = sift_tracks(v1.image, v2.image, p1, p2, np.zeros((0, 2)), 4.0, 1.0,
                                   1.0, Hr)
            ok = fb <= 1.0
            assert ok.sum() >= 20
            err.append(np.median(sampson_px(a[ok], b[ok], R, t)))
        assert err[1] < err[0]

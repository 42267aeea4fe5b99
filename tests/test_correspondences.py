"""Correspondences on synthetic pairs made by warping a real image (a bundled fountain-P11
view) with a known homography or a known depth map and camera motion: the samples must land
on the known correspondences to sub-pixel accuracy, in image 2's own pixels."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from twoview_cli.correspondences import find_correspondences
from twoview_cli.correspondences.guidance import (apply_homography, fit_homography,
                                                  scale_matrix, sift_matches)
from twoview_cli.correspondences.sampling import grid_points, textured_points
from twoview_cli.correspondences.synthetic_warp import depth_pair, homography_pair, similarity
from twoview_cli.errors import InputError

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "fountain-P11" / "0005.jpg"
GRID = (20, 15)


@pytest.fixture(scope="module")
def texture():
    """A real 768 x 512 grey view (fountain-P11 0005 at half size)."""
    return cv2.resize(cv2.imread(str(SAMPLE), cv2.IMREAD_GRAYSCALE), (768, 512),
                      interpolation=cv2.INTER_AREA)


def endpoint_errors(pair, **kw):
    c = find_correspondences(pair.image1, pair.image2, grid=GRID, **kw)
    e = np.linalg.norm(c.x2_px - pair.to2(c.x1_px), axis=1)
    return c, e[c.keep]


class TestFindCorrespondences:
    # Noise 2 grey levels + JPEG 90 on both images.  Measured on these pairs: median 0.04 px
    # (homography) and 0.075 px (depth), 95th percentile 0.11-0.21 px; the bounds leave ~2x.

    def test_homography_warp_sub_pixel(self, texture):
        H = similarity(texture.shape, 4, 1.05, 15, -10, (3e-5, 1e-5))
        pair = homography_pair(texture, H, noise_std=2, jpeg_quality=90,
                               rng=np.random.default_rng(1))
        c, e = endpoint_errors(pair)
        assert c.keep.mean() > 0.8
        assert np.median(e) < 0.1 and np.percentile(e, 95) < 0.4
        assert c.guidance.kind == "homography"

    def test_depth_warp_sub_pixel(self, texture):
        K = np.array([[690.0, 0, 384], [0, 690, 256], [0, 0, 1]])

        def depth(x):
            bump = np.exp(-((x[:, 0] - 350) ** 2 + (x[:, 1] - 250) ** 2) / (2 * 125 ** 2))
            return 10 + 3 * bump + 0.004 * x[:, 0]

        R = Rotation.from_rotvec([0.02, -0.08, 0.03]).as_matrix()
        pair = depth_pair(texture, K, R, np.array([1.0, 0.1, 0.2]), depth, noise_std=2,
                          jpeg_quality=90, rng=np.random.default_rng(2))
        c, e = endpoint_errors(pair)
        assert c.keep.mean() > 0.8
        assert np.median(e) < 0.15 and np.percentile(e, 95) < 0.5

    @pytest.mark.parametrize("guidance", ["homography", "none"])
    def test_different_sizes_in_image2_pixels(self, texture, guidance):
        # image 2 from a 1.25x larger camera: x2 must come back in image 2's own pixels
        H = scale_matrix(1.25, 1.25) @ similarity(texture.shape, 3, 1.0, 10, 5)
        pair = homography_pair(texture, H, size2=(960, 640), noise_std=2, jpeg_quality=90,
                               rng=np.random.default_rng(3))
        c, e = endpoint_errors(pair, guidance=guidance)
        assert c.keep.mean() > 0.8
        assert np.median(e) < 0.2 and np.percentile(e, 95) < 0.6
        assert c.cov2_px.shape == (len(c.x1_px), 2, 2)

    def test_reduced_flow_resolution_returns_full_size_pixels(self, texture):
        # a 1536 x 1024 pair matched at 768 px: errors stay sub-pixel in full-size pixels
        big = cv2.resize(texture, (1536, 1024), interpolation=cv2.INTER_CUBIC)
        H = similarity(big.shape, 4, 1.05, 30, -20, (1.5e-5, 5e-6))
        pair = homography_pair(big, H, noise_std=2, rng=np.random.default_rng(8))
        c, e = endpoint_errors(pair, max_side=768)       # measured: 0.05 / 0.15 px
        assert c.keep.mean() > 0.8
        assert np.median(e) < 0.1 and np.percentile(e, 95) < 0.4
        assert c.x1_px[:, 0].max() > 1400 and c.x1_px[:, 1].max() > 900

    def test_guidance_follows_a_displacement_dis_loses(self, texture):
        # 20 degrees and 170 px: plain DIS keeps ~5 % of the samples, off by ~100 px
        H = similarity(texture.shape, 20, 1.0, 150, 75)
        pair = homography_pair(texture, H, noise_std=2, jpeg_quality=90,
                               rng=np.random.default_rng(4))
        plain = find_correspondences(pair.image1, pair.image2, grid=GRID, guidance="none")
        e_plain = np.linalg.norm(plain.x2_px - pair.to2(plain.x1_px), axis=1)
        assert plain.keep.mean() < 0.3 and np.nanmedian(e_plain) > 5
        c, e = endpoint_errors(pair)
        assert c.keep.mean() > 0.5
        assert np.median(e) < 0.1 and np.percentile(e, 95) < 0.4

    def test_dense_forward_backward_rejects_like_lk(self, texture):
        H = similarity(texture.shape, 4, 1.05, 15, -10)
        pair = homography_pair(texture, H, noise_std=2, rng=np.random.default_rng(5))
        c, e = endpoint_errors(pair, fb_check="dense", sampling="grid")
        # followed by the flow: kept, or dropped after it by the silhouette rule (when it runs)
        assert (c.keep | (c.reason == "silhouette")).mean() > 0.8 and np.median(e) < 0.1
        assert np.all(np.isfinite(c.fb_error_px[c.keep]))
        assert np.all(c.fb_error_px[c.keep] <= 1.0)

    def test_bad_option_raises(self, texture):
        with pytest.raises(InputError, match="sampling"):
            find_correspondences(texture, texture, sampling="random")
        with pytest.raises(InputError, match="guidance"):
            find_correspondences(texture, texture, guidance="sift")


def guidance_homography(grey1, grey2, max_side=640):
    """The guidance's homography alone: SIFT on copies reduced to max_side, then the fit."""
    return fit_homography(sift_matches(grey1, grey2, max_side), grey1.shape, grey2.shape)[0]


class TestGuidanceHomography:
    def test_recovers_the_homography(self, texture):
        H = similarity(texture.shape, 12, 1.1, 60, -30, (5e-5, -2e-5))
        pair = homography_pair(texture, H, noise_std=2, rng=np.random.default_rng(6))
        g = guidance_homography(pair.image1, pair.image2, max_side=512)
        pts = grid_points(768, 512, (5, 4))
        # SIFT at 2/3 size: a few tenths of a pixel at full size, well inside DIS's reach
        err = np.linalg.norm(apply_homography(g.H, pts) - apply_homography(H, pts), axis=1)
        assert g.kind == "homography" and g.inliers >= 15
        assert err.max() < 1.5

    def test_textureless_falls_back_to_the_size_ratio(self):
        flat1 = np.full((200, 300), 128, np.uint8)
        flat2 = np.full((400, 600), 128, np.uint8)
        g = guidance_homography(flat1, flat2)
        assert g.kind == "scale"
        np.testing.assert_allclose(apply_homography(g.H, np.array([[-0.5, -0.5], [299.5, 199.5]])),
                                   [[-0.5, -0.5], [599.5, 399.5]], atol=1e-12)


class TestTexturedPoints:
    def test_one_point_per_cell_at_its_strongest_texture(self):
        rng = np.random.default_rng(7)
        img = np.full((120, 160), 100, np.uint8)
        grid = (4, 3)
        want = []
        for cy in range(3):
            for cx in range(4):                     # one small checker inside each cell's centre
                x, y = 40 * cx + 14 + rng.integers(0, 12), 40 * cy + 14 + rng.integers(0, 12)
                img[y - 2:y, x - 2:x] = 200
                img[y:y + 2, x:x + 2] = 200
                want.append((x - 0.5, y - 0.5))
        pts = textured_points(img, grid, block=3)
        assert pts.shape == (12, 2)
        np.testing.assert_array_less(np.abs(pts - np.array(want)), 2.01)   # on the checker
        lam = cv2.cornerMinEigenVal(img, 3)
        for (x, y), (cx, cy) in zip(pts.astype(int), grid_points(160, 120, grid)):
            # the strongest pixel of the cell's central half (20 x 20 about its centre)
            x0, y0 = int(round(cx + 0.5 - 10)), int(round(cy + 0.5 - 10))
            assert x0 <= x < x0 + 20 and y0 <= y < y0 + 20
            assert lam[y, x] == lam[y0:y0 + 20, x0:x0 + 20].max()


def test_sift_pair_on_two_threads_gives_the_same_features(texture):
    """guidance.sift_pair runs the second image's SIFT on a thread where OpenCV may use more
    than one (the suite's workers get one: set two here): the features are those of one
    image after the other, bit for bit."""
    from twoview_cli.correspondences.guidance import sift_features, sift_pair
    g1, g2 = texture, np.ascontiguousarray(texture[::-1])
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        pair = sift_pair(g1, g2, 1000)
    finally:
        cv2.setNumThreads(before)
    for a, b in zip(pair, (sift_features(g1, 1000), sift_features(g2, 1000))):
        assert len(a.pts) > 100 and np.array_equal(a.pts, b.pts) and np.array_equal(a.desc, b.desc)

"""Correspondences where one homography cannot guide (issue 20): samples where the image has
texture (spread), the turntable renderer's exact geometry, the guidance actually used and its
evidence, the interpolated map's conventions, the SIFT tracks, given extra sample points.
Pairs: a textured box on black rendered 25 degrees apart (known cameras), and homography warps
of a bundled fountain-P11 view (known flow)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from twoview_cli.correspondences import find_correspondences
from twoview_cli.correspondences.guidance import apply_homography, sift_matches, texture_box
from twoview_cli.correspondences.interpolated import (fundamental_inliers, interpolated_map,
                                                      sample_field)
from twoview_cli.correspondences.sampling import spread_points
from twoview_cli.correspondences.synthetic_turntable import (orbit_camera, prism_faces,
                                                             render_prism, turntable_views)
from twoview_cli.correspondences.synthetic_warp import homography_pair, similarity

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "fountain-P11"
K = np.array([[700.0, 0, 383.5], [0, 700.0, 255.5], [0, 0, 1]])     # 768 x 512
SIZE = (768, 512)


@pytest.fixture(scope="module")
def texture():
    """A real 768 x 512 grey view (fountain-P11 0005 at half size)."""
    return cv2.resize(cv2.imread(str(SAMPLE / "0005.jpg"), cv2.IMREAD_GRAYSCALE), SIZE,
                      interpolation=cv2.INTER_AREA)


@pytest.fixture(scope="module")
def box_views():
    """Two views of a textured box on black, 25 degrees apart (noise 2 grey levels)."""
    img = cv2.imread(str(SAMPLE / "0004.jpg"), cv2.IMREAD_GRAYSCALE)
    tex = [np.ascontiguousarray(img[y:y + 300, x:x + 300])
           for x, y in ((100, 300), (600, 200), (900, 100), (300, 600), (1100, 600))]
    return turntable_views(tex, K, SIZE, 25.0, 2)


def sampson_px(x1, x2, R, t):
    """Sampson distances (N,) of pixel pairs to the true epipolar geometry (x2 = R x1 + t)."""
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    F = np.linalg.inv(K).T @ tx @ R @ np.linalg.inv(K)
    a, b = np.column_stack([x1, np.ones(len(x1))]), np.column_stack([x2, np.ones(len(x2))])
    l2, l1 = a @ F.T, b @ F
    return np.abs(np.sum(b * l2, 1)) / np.sqrt(l2[:, 0] ** 2 + l2[:, 1] ** 2 + l1[:, 0] ** 2
                                               + l1[:, 1] ** 2)


def relative(v1, v2):
    R = v2.R @ v1.R.T
    return R, v2.t - R @ v1.t


class TestTurntable:
    def test_orbit_camera_looks_at_the_axis_from_its_distance(self):
        for az, el in ((0, 0), (25, 20), (200, -10)):
            R, t = orbit_camera(az, el, 2.5)
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) == pytest.approx(1.0)
            np.testing.assert_allclose(t, [0, 0, 2.5], atol=1e-12)    # origin on the axis
            assert abs(R[0, 1]) < 1e-12                                 # x axis horizontal

    def test_faces_point_outwards(self):
        for sides in (4, 24):
            for P0, a, b, n in prism_faces(sides, 0.5, 1.0):
                assert n @ (P0 + 0.5 * a + 0.5 * b) > 0
                assert abs(n @ a) < 1e-12 and abs(n @ b) < 1e-12

    def test_a_face_point_lands_where_the_camera_projects_it(self):
        # A smooth texture (a ramp), no shading: the image at the projection of a face point
        # is the texture's value there.  The ramp climbs 0.5 grey levels per texel and a texel
        # is ~0.6 image px here: agreement within 1.5 grey levels is placement within ~2
        # image px, where a mirrored face or a half-face offset would miss by 30-100.
        ramp = np.tile(np.linspace(20, 220, 400, dtype=np.float32), (400, 1)).astype(np.uint8)
        R, t = orbit_camera(10.0, 15.0, 2.5)
        img = render_prism([ramp] * 5, K, R, t, SIZE, ambient=1.0)
        C = -R.T @ t
        P0, a, b, n = max(prism_faces(4, 0.5, 1.0)[:4],                  # the facing side
                          key=lambda f: f[3] @ (C - f[0] - 0.5 * f[1] - 0.5 * f[2]))
        for u in (0.3, 0.5, 0.7):
            X = P0 + u * a + 0.5 * b
            q = K @ (R @ X + t)
            px = q[:2] / q[2]
            val = cv2.getRectSubPix(img, (1, 1), tuple(px))[0, 0]
            expect = 20 + 200 * (u * 400 - 0.5) / 399
            assert abs(val - expect) < 1.5

    def test_background_is_black(self, box_views):
        img = box_views[0].image
        assert np.median(img[:40, :40]) < 8 and img[200:300, 330:430].mean() > 40


class TestSpreadSamples:
    def test_on_an_object_on_black_every_sample_is_on_the_object(self, box_views):
        img = box_views[0].image
        p = spread_points(img, 600)
        inside = cv2.blur(img, (15, 15))[p[:, 1].astype(int), p[:, 0].astype(int)] > 10
        assert inside.all() and len(p) > 150

    def test_samples_keep_their_distance_and_fill_a_textured_image(self, texture):
        n = 600
        p = spread_points(texture, n)
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p)) * 1e9
        assert d.min() >= 0.5 * np.sqrt(texture.size / n) - 1e-9
        assert 0.9 * n <= len(p) <= n

    def test_spread_is_one_per_cell_on_an_image_textured_all_over(self, texture):
        pair = homography_pair(texture, similarity(texture.shape, 2, 1.0, 10, 5))
        a, b = (find_correspondences(pair.image1, pair.image2, grid=(20, 15), sampling=m,
                                     sparse="never") for m in ("spread", "texture"))
        assert texture_box(texture) == (0, 0, texture.shape[1], texture.shape[0])
        np.testing.assert_array_equal(a.x1_px, b.x1_px)

    def test_texture_box_holds_the_object(self, box_views):
        img = box_views[0].image
        x0, y0, x1, y1 = texture_box(img)
        ys, xs = np.nonzero(cv2.blur(img, (5, 5)) > 30)
        assert x0 <= np.percentile(xs, 1) and x1 >= np.percentile(xs, 99)
        assert (x1 - x0) * (y1 - y0) < 0.6 * img.size


class TestGuidance:
    def test_auto_on_a_homography_keeps_the_homography(self, texture):
        pair = homography_pair(texture, similarity(texture.shape, 5, 1.05, 30, -20), noise_std=2)
        c = find_correspondences(pair.image1, pair.image2, grid=(20, 15))
        g = c.guidance
        assert g.requested == "auto" and g.kind == "homography" and g.fallback == ""
        # followed: the flow's verdict, before the silhouette rule (when it runs)
        assert list(g.followed) == ["homography"]
        assert g.followed["homography"] == c.keep.sum() + c.rejected["silhouette"]
        assert g.sift1_px.shape == g.sift2_px.shape and g.sift_inliers.shape == (len(g.sift1_px),)
        # the shared SIFT matches are in full-size pixels: the inliers obey the true H
        e = np.linalg.norm(pair.to2(g.sift1_px[g.sift_inliers]) - g.sift2_px[g.sift_inliers], axis=1)
        assert np.median(e) < 1.0
        assert g.h_fraction > 0.9
        assert (c.reason[c.keep] == "").all() and (c.reason[~c.keep] != "").all()

    def test_interpolated_map_follows_the_matches(self, texture):
        # The map in flow-resolution pixels (here half size) of a known homography: its
        # error at the matched points is the SIFT localisation's (~1 px at 640 px) or less.
        H = similarity(texture.shape, 4, 1.03, 25, 10)
        pair = homography_pair(texture, H, noise_std=2)
        m = sift_matches(pair.image1, pair.image2, 320)
        inl = fundamental_inliers(m.p1, m.p2, 1.0)
        mp = interpolated_map(m.r1, m.r2, m.p1[inl], m.p2[inl], texture.shape, m.A1, m.A2)
        x = apply_homography(np.linalg.inv(m.A1), m.p1[inl])
        assert mp.shape == texture.shape + (2,)
        assert np.median(np.linalg.norm(sample_field(mp, x) - pair.to2(x), axis=1)) < 1.5

    def test_every_kept_sample_on_the_turning_box_obeys_the_true_geometry(self, box_views):
        v1, v2 = box_views
        R, t = relative(v1, v2)
        for kw in (dict(), dict(guidance="interpolated"), dict(sparse="always")):
            c = find_correspondences(v1.image, v2.image, grid=(30, 20), **kw)
            d = sampson_px(c.x1_px[c.keep], c.x2_px[c.keep], R, t)
            assert c.keep.sum() >= 40
            assert np.median(d) < 0.5 and np.mean(d < 2.0) > 0.9, kw
            assert c.guidance.kind in c.guidance.followed

    def test_sift_tracks_join_last_and_are_true(self, box_views):
        v1, v2 = box_views
        R, t = relative(v1, v2)
        c = find_correspondences(v1.image, v2.image, grid=(30, 20), sparse="always")
        sift = c.source == "sift"
        assert sift.any() and not sift[:np.argmax(sift)].any()     # all after the flow's
        k = sift & c.keep
        assert k.sum() >= 10
        assert np.median(sampson_px(c.x1_px[k], c.x2_px[k], R, t)) < 0.5
        assert np.isfinite(c.cov1_px[k]).all()

    def test_given_points_are_sampled_in_their_cells(self, texture):
        """On an image textured all over the samples stay one per cell (the correlation
        inflation is measured on that grid): each given point replaces its cell's sample."""
        pair = homography_pair(texture, similarity(texture.shape, 3, 1.0, 12, 5))
        pts = np.array([[200.25, 150.5], [400.0, 300.0], [600.5, 100.75]])
        c = find_correspondences(pair.image1, pair.image2, grid=(20, 15), points1_px=pts,
                                 sparse="never")
        assert len(c.x1_px) == 20 * 15
        at = [int(np.argmin(np.linalg.norm(c.x1_px - p, axis=1))) for p in pts]
        np.testing.assert_allclose(c.x1_px[at], pts, atol=1e-9)
        assert np.all(np.linalg.norm(c.x2_px[at] - pair.to2(pts), axis=1) < 0.5)


class TestLKSizes:
    def test_images_of_different_sizes_track(self):
        """LK between images of different sizes (unrelated scenes through the sparse stage):
        a shifted crop is followed exactly where it overlaps."""
        from twoview_cli.correspondences.subpixel import lk_track
        rng = np.random.default_rng(3)
        big = cv2.GaussianBlur((rng.random((200, 300)) * 255).astype(np.uint8), (0, 0), 2)
        small = np.ascontiguousarray(big[5:125, 7:167])           # x_small = x_big - (7, 5)
        pa = np.array([[60.0, 40.0], [100.0, 80.0]])
        got = lk_track(big, small, pa, pa - [7.0, 5.0] + 0.8)
        np.testing.assert_allclose(got, pa - [7.0, 5.0], atol=0.05)

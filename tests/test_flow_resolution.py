"""Decoding at the flow's size (flow_resolution.py, calibration.images.load_image_reduced): the
reduced pair gives exactly the correspondences of the full-size path, mapped back to full-size
pixels; JPEG draft decoding stays within JPEG rounding of full decoding and still verifies the
whole file."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from twoview_cli.calibration.images import load_image, load_image_reduced, reduce_to
from twoview_cli.correspondences import find_correspondences
from twoview_cli.correspondences.synthetic_warp import homography_pair, similarity
from twoview_cli.errors import ImageError
from twoview_cli.flow_resolution import (FlowPair, colours_at, flow_scale, pair_correspondences,
                                         read_pair)

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "fountain-P11" / "0005.jpg"


@pytest.fixture(scope="module")
def pair():
    """A real 1536 x 1024 grey view and its warp by a known similarity (noise 2, JPEG 90)."""
    g = cv2.imread(str(SAMPLE), cv2.IMREAD_GRAYSCALE)
    return homography_pair(g, similarity(g.shape, 3.0, 1.02, 12.0, -7.0), noise_std=2.0,
                           jpeg_quality=90, rng=np.random.default_rng(0))


@pytest.fixture(scope="module")
def big_jpeg(tmp_path_factory):
    """fountain 0005 upsampled to 3072 x 2048 and saved at JPEG quality 95."""
    p = tmp_path_factory.mktemp("big") / "big.jpg"
    big = cv2.resize(cv2.imread(str(SAMPLE)), (3072, 2048), interpolation=cv2.INTER_CUBIC)
    cv2.imwrite(str(p), big, [cv2.IMWRITE_JPEG_QUALITY, 95])
    return p


class TestPairCorrespondences:
    def test_reduced_pair_is_the_full_size_path(self, pair):
        """The same reduction done before (FlowPair) or inside find_correspondences
        (max_side): the same samples, checks, noise shapes and guidance, in full-size pixels,
        to rounding (1e-9 px)."""
        side, kw = 640, dict(grid=(16, 12), seed=0)
        s = flow_scale(1536, 1024, side)
        size = (round(1536 * s), round(1024 * s))
        fp = FlowPair(grey1=reduce_to(pair.image1, size), grey2=reduce_to(pair.image2, size),
                      colour1=np.zeros((*size[::-1], 3), np.uint8), size1=(1536, 1024),
                      size2=(1536, 1024), scale=s)
        a = find_correspondences(pair.image1, pair.image2, max_side=side, fb_threshold_px=1.0, **kw)
        b = pair_correspondences(fp, 1.0, **kw)
        assert np.array_equal(a.keep, b.keep) and a.rejected == b.rejected
        assert 0.5 * len(a.keep) < a.keep.sum() < len(a.keep)      # both outcomes occur
        for name in ("x1_px", "x2_px", "fb_error_px", "cov1_px", "cov2_px"):
            u, v = getattr(a, name), getattr(b, name)
            assert np.array_equal(np.isnan(u), np.isnan(v)), name
            assert np.nanmax(np.abs(u - v)) < 1e-9 * max(1.0, np.nanmax(np.abs(u))), name
        assert np.abs(a.guidance.H - b.guidance.H).max() < 1e-9
        assert a.guidance.kind == b.guidance.kind == "homography"

    def test_full_size_pair_is_untouched(self, pair):
        fp = FlowPair(grey1=pair.image1, grey2=pair.image2,
                      colour1=np.zeros((1024, 1536, 3), np.uint8), size1=(1536, 1024),
                      size2=(1536, 1024), scale=1.0)
        a = find_correspondences(pair.image1, pair.image2, grid=(12, 8), max_side=None)
        b = pair_correspondences(fp, 1.0, grid=(12, 8))
        assert np.array_equal(a.x2_px, b.x2_px, equal_nan=True) and np.array_equal(a.keep, b.keep)


class TestLoadImageReduced:
    def test_draft_within_jpeg_rounding_of_full_decoding(self, big_jpeg):
        """The DCT-scaled decode (1/2 here) and area averaging of the full decode are two
        8-bit roundings of the same 2x2 means: they differ by at most 1-2 grey levels, by
        less than half a level on average, with no offset beyond that."""
        size = (1536, 1024)
        g_full, rgb_full = load_image(big_jpeg)
        ref = reduce_to(g_full, size).astype(int)
        for colour in (True, False):
            g, rgb, full = load_image_reduced(big_jpeg, size, colour)
            assert g.shape == (1024, 1536) and full == (3072, 2048)
            d = g.astype(int) - ref
            assert np.abs(d).max() <= 2 and np.abs(d).mean() < 0.5 and abs(d.mean()) < 0.5
            assert (rgb is None) != colour
        assert rgb_full.shape == (2048, 3072, 3)
        _, rgb, _ = load_image_reduced(big_jpeg, size, True)
        assert rgb.shape == (1024, 1536, 3)                 # decoded at 1/2: the flow's size

    def test_colour_side_keeps_the_picture(self, big_jpeg):
        _, rgb, _ = load_image_reduced(big_jpeg, (384, 256), True, colour_side=1024)
        assert max(rgb.shape) >= 1024

    def test_truncated_jpeg_is_refused_in_draft_mode(self, big_jpeg, tmp_path):
        data = big_jpeg.read_bytes()
        (tmp_path / "cut.jpg").write_bytes(data[: len(data) * 2 // 3])
        with pytest.raises(ImageError, match="truncated or corrupt"):
            load_image_reduced(tmp_path / "cut.jpg", (768, 512), False)

    def test_png_is_decoded_whole_and_reduced_exactly(self, tmp_path):
        g = cv2.imread(str(SAMPLE), cv2.IMREAD_GRAYSCALE)
        cv2.imwrite(str(tmp_path / "a.png"), g)
        r, _, full = load_image_reduced(tmp_path / "a.png", (768, 512), False)
        assert full == (1536, 1024) and np.array_equal(r, reduce_to(g, (768, 512)))


class TestReadPair:
    def test_sizes_scale_and_colours(self, big_jpeg):
        fp = read_pair(big_jpeg, big_jpeg, 1536, 10 ** 8, colour_side=1024)
        assert fp.scale == 0.5 and fp.size1 == fp.size2 == (3072, 2048)
        assert fp.grey1.shape == fp.grey2.shape == (1024, 1536)
        x = np.array([[0.0, 0.0], [3071.0, 2047.0], [1000.4, 500.6]])
        h, w = fp.colour1.shape[:2]
        c = colours_at(fp, x)
        assert np.array_equal(c[0], fp.colour1[0, 0]) and np.array_equal(c[1], fp.colour1[h - 1, w - 1])
        assert np.array_equal(c[2], fp.colour1[250, 500])   # (x + 0.5) / 2 - 0.5, rounded

    def test_too_small_a_flow_size_is_refused_before_decoding(self, big_jpeg):
        from twoview_cli.errors import InputError
        with pytest.raises(InputError, match="3072x2048 .* to 80x53"):
            read_pair(big_jpeg, big_jpeg, 80, 10 ** 8)

    def test_no_reduction_at_the_flow_size(self):
        fp = read_pair(SAMPLE, SAMPLE, 1536, 10 ** 8)
        g, rgb = load_image(SAMPLE)
        assert fp.scale == 1.0 and np.array_equal(fp.grey1, g) and np.array_equal(fp.colour1, rgb)
        x = np.array([[10.2, 20.7], [1535.0, 1023.0]])
        assert np.array_equal(colours_at(fp, x), rgb[[21, 1023], [10, 1535]])

"""Per-point noise shapes: the structure-tensor covariance sigma^2 G^-1 against the Monte Carlo
spread of Lucas-Kanade matches on noisy copies of real patches, and the per-pair
normalisation of the unit-sigma shapes."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from twoview_cli.correspondences import find_correspondences
from twoview_cli.correspondences.noise import covariance_shapes, inverse_2x2, structure_tensors
from twoview_cli.correspondences.sampling import textured_points
from twoview_cli.correspondences.subpixel import lk_track

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "fountain-P11" / "0005.jpg"


@pytest.fixture(scope="module")
def texture():
    return cv2.resize(cv2.imread(str(SAMPLE), cv2.IMREAD_GRAYSCALE), (768, 512),
                      interpolation=cv2.INTER_AREA)


class TestStructureTensors:
    def test_lk_spread_matches_sigma2_G_inverse(self, texture):
        # Image 2 = image 1 shifted by whole pixels (no resampling) + Gaussian noise, rounded:
        # noise variance sigma^2 + 1/12 per pixel.  Whitened by G = L L^T, the LK errors must
        # have unit covariance.  3,000+ samples: sampling error of a variance ~2.5 %, bound 15 %.
        rng = np.random.default_rng(11)
        win, sigma = 21, 4.0
        pts = textured_points(texture, (12, 8))
        pts = pts[(pts[:, 0] > 30) & (pts[:, 0] < 738) & (pts[:, 1] > 30) & (pts[:, 1] < 482)]
        L = np.linalg.cholesky(structure_tensors(texture, pts, win))
        shift = np.array([3.0, -2.0])
        base = np.roll(texture, (-2, 3), axis=(0, 1)).astype(float)
        z = []
        for _ in range(40):
            noisy = np.clip(np.round(base + rng.normal(0, sigma, base.shape)), 0, 255)
            got = lk_track(texture, noisy.astype(np.uint8), pts,
                           pts + shift + rng.uniform(-0.5, 0.5, pts.shape), win=win, levels=0,
                           iters=50)
            e = got - (pts + shift)
            z.append(np.einsum("nji,nj->ni", L, e) / np.sqrt(sigma ** 2 + 1 / 12))
        z = np.concatenate(z)
        z = z[np.isfinite(z).all(1)]
        assert len(z) > 3000
        C = np.cov(z.T)
        np.testing.assert_allclose(np.diag(C), [1.0, 1.0], rtol=0.15)
        assert abs(C[0, 1]) < 0.15

    def test_matches_a_direct_sum_at_integer_points(self, texture):
        pts = np.array([[100.0, 80.0], [400.0, 300.0]])
        G = structure_tensors(texture, pts, 9)
        f = texture.astype(float)
        for p, g in zip(pts.astype(int), G):
            ys, xs = slice(p[1] - 4, p[1] + 5), slice(p[0] - 4, p[0] + 5)
            gx = 0.5 * (f[ys, p[0] - 3:p[0] + 6] - f[ys, p[0] - 5:p[0] + 4])
            gy = 0.5 * (f[p[1] - 3:p[1] + 6, xs] - f[p[1] - 5:p[1] + 4, xs])
            want = [[np.sum(gx * gx), np.sum(gx * gy)], [np.sum(gx * gy), np.sum(gy * gy)]]
            np.testing.assert_allclose(g, want, rtol=1e-6)

    def test_many_points_in_chunks(self, texture):
        # cv2.remap limits a map to SHRT_MAX rows: 3,000 points are gathered in chunks
        pts = np.random.default_rng(14).uniform(15, 490, (3000, 2))
        G = structure_tensors(texture, pts)
        np.testing.assert_array_equal(G[2000:2010], structure_tensors(texture, pts[2000:2010]))

    def test_inverse(self):
        rng = np.random.default_rng(12)
        A = rng.normal(size=(50, 2, 2))
        G = A @ A.transpose(0, 2, 1) + 0.1 * np.eye(2)
        np.testing.assert_allclose(inverse_2x2(G) @ G, np.broadcast_to(np.eye(2), G.shape),
                                   atol=1e-9)


class TestCovarianceShapes:
    def test_normalised_to_unit_median_variance(self, texture):
        rng = np.random.default_rng(13)
        x1 = rng.uniform(20, 500, (200, 2))
        x2 = x1 + rng.normal(0, 3, x1.shape)
        keep = rng.uniform(size=200) < 0.8
        C1, C2 = covariance_shapes(texture, x1, texture, x2, keep)
        tr = (np.trace(C1, axis1=1, axis2=2) + np.trace(C2, axis1=1, axis2=2)) / 4
        assert np.median(tr[keep]) == pytest.approx(1.0, rel=1e-12)
        assert np.all(np.linalg.eigvalsh(C1) > 0) and np.all(np.linalg.eigvalsh(C2) > 0)
        # shapes are (G + ridge I)^-1 up to the one shared factor
        G1, G2 = structure_tensors(texture, x1), structure_tensors(texture, x2)
        ridge = 1e-3 * np.median(np.r_[np.trace(G1[keep], axis1=1, axis2=2),
                                       np.trace(G2[keep], axis1=1, axis2=2)])
        ratio = C1 / inverse_2x2(G1, ridge)
        np.testing.assert_allclose(ratio, ratio[0, 0, 0], rtol=1e-9)

    def test_rejected_targets_have_nan_shapes(self, texture):
        c = find_correspondences(texture, np.roll(texture, 400, axis=1), grid=(8, 6),
                                 guidance="none")
        undefined = ~np.isfinite(c.x2_px).all(1)
        assert undefined.any()
        assert np.isnan(c.cov2_px[undefined]).all()
        assert np.isfinite(c.cov1_px[~undefined]).all()

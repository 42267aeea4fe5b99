"""trim.py: essential-matrix inliers far beyond the others' Sampson residuals are dropped and
the general path redone; Gaussian samples lose about one in a thousand."""

import numpy as np
from scipy import stats

from twoview_cli.calibration import Calibration
from twoview_cli.estimation import ConsistentSamples, IntrinsicsStd, estimate_general
from twoview_cli.metrics import rotation_error_deg
from twoview_cli.run_options import RunOptions
from twoview_cli.synthetic import make_scene
from twoview_cli.trim import CUT, MIN_KEPT, residual_outliers

NO_STD = IntrinsicsStd(None, None, True)


class TestCut:
    def test_cut_is_the_quantile_over_the_median(self):
        assert np.isclose(CUT, stats.chi2.ppf(0.999, 1) / stats.chi2.median(1), rtol=1e-4)

    def test_gaussian_samples_lose_one_in_a_thousand(self):
        rng = np.random.default_rng(1)
        z2 = 7.0 * rng.chisquare(1, 200_000)          # any scale above MIN_Z2: the median's
        # 0.1 % of 200000 = 200 expected (binomial std 14): 120-280 holds at ~1e-8
        assert 120 <= residual_outliers(z2).sum() <= 280

    def test_gross_errors_go_the_rest_stay(self):
        rng = np.random.default_rng(2)
        for share in (0.05, 0.2):
            z2 = rng.chisquare(1, 1000)
            k = int(share * 1000)
            z2[:k] = 400.0                                 # 20 std on 5 % or 20 % of them
            out = residual_outliers(z2)
            assert out[:k].all() and out[k:].mean() < 0.005

    def test_nothing_dropped_without_a_scale_or_survivors(self):
        assert not residual_outliers(np.zeros(50)).any()
        tiny = np.full(50, 1e-12)
        tiny[0] = 1e-6                                     # 1e6 x the median, yet 0.001 px
        assert not residual_outliers(tiny).any()
        assert not residual_outliers(np.full(50, np.nan)).any()
        z2 = np.ones(MIN_KEPT + 2)
        z2[:3] = 1e6                                       # would leave MIN_KEPT - 1
        assert not residual_outliers(z2).any()


def _general_samples(rng, n=200, sigma_px=0.1, f=800.0, bad=()):
    """A Section-V scene seen at focal f with sigma_px noise, every sample an inlier; the
    samples `bad` moved 2 px (20 std) in image 2: a flow's heavy tail."""
    s = make_scene(n, (0.3, 1.0, 0.2), 6.0, (1.0, 0.2, -0.3), rounding=False, rng=rng)
    x1 = s.x1_n + rng.normal(0, sigma_px / f, s.x1_n.shape)
    x2 = s.x2_n + rng.normal(0, sigma_px / f, s.x2_n.shape)
    x2[list(bad)] += 2.0 / f * np.array([0.6, 0.8])
    eye = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
    kept = ConsistentSamples(idx=np.arange(n), x1_px=x1 * f, x2_px=x2 * f, x1_n=x1, x2_n=x2,
                             essential=np.ones(n, bool), cov1_px=eye, cov2_px=eye)
    return s, kept


class TestGeneralPath:
    def test_heavy_tail_dropped_and_the_motion_refitted(self):
        rng = np.random.default_rng(3)
        bad = range(0, 200, 20)
        s, kept = _general_samples(rng, bad=bad)
        cal = Calibration(np.diag([800.0, 800.0, 1.0]), np.zeros(5), 2000, 2000)
        opts = RunOptions()
        est = estimate_general(kept, 200, cal, cal, opts, 1e-3, None, NO_STD)
        raw = estimate_general(kept, 200, cal, cal, opts, 1e-3, None, NO_STD, trim=False)
        assert set(np.flatnonzero(est.trimmed)) == set(bad)
        assert est.used.sum() == 190 and not est.used[list(bad)].any()
        assert raw.trimmed is None and raw.used.all()
        # the tail inflated sigma ~3x and moved the motion; without it both are the noise's
        assert 0.08 < est.noise.sigma_px < 0.12 < 0.2 < raw.noise.sigma_px
        assert rotation_error_deg(est.motion.R, s.R) < rotation_error_deg(raw.motion.R, s.R)

    def test_noise_free_still_exact(self):
        rng = np.random.default_rng(4)
        s, kept = _general_samples(rng, sigma_px=0.0)
        cal = Calibration(np.diag([800.0, 800.0, 1.0]), np.zeros(5), 2000, 2000)
        est = estimate_general(kept, 200, cal, cal, RunOptions(sigma=0.1), 1e-3, None, NO_STD)
        assert rotation_error_deg(est.motion.R, s.R) < 1e-7
        assert np.abs(est.motion.T / np.linalg.norm(est.motion.T) - s.T / np.linalg.norm(s.T)).max() < 1e-9

"""blocks.py: the error bars checked by the scatter of the samples' spatial blocks.

Monte Carlo on the general path (estimate_general) and on the planar fit: under the noise
model the blocks' variance averages its expectation and the bars are rarely widened; with
errors shared by regions of the image that the model does not know, the blocks measure the
actual variance and the widened bars cover it better than the model's.

Trial counts by power: a block ratio^2 has a relative std of about sqrt(2 / nu) ~ 0.4 (nu ~
12 effective blocks), so its mean over 80 trials has a std of ~0.045 and a 20 % error in the
expectation is ~4.4 of them; the tolerances are 4-5 such std.
"""

import numpy as np
import pytest
from scipy import stats

from twoview_cli.blocks import (MIN_PER_BLOCK, chi2_quantile, check_blocks, spatial_blocks,
                                transfer_check)
from twoview_cli.calibration import Calibration
from twoview_cli.estimation import ConsistentSamples, IntrinsicsStd, estimate_general
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.motion.planar import planar_linearization, planar_motion
from twoview_cli.run_options import RunOptions
from twoview_cli.synthetic import make_scene

from planar_scenes import F_PX, make_pixel_scene

NO_STD = IntrinsicsStd(None, None, True)
F, N, C = 800.0, 400, 1000.0


class TestParts:
    @pytest.mark.parametrize("nu", [1, 2, 3, 5, 8, 15, 40, 200])
    def test_wilson_hilferty_quantile(self, nu):
        assert chi2_quantile(nu) == pytest.approx(stats.chi2.ppf(0.99, nu), rel=0.01)

    def test_blocks_are_equal_disjoint_cells_of_the_samples(self):
        rng = np.random.default_rng(0)
        for pts in (rng.uniform(0, [1536, 1024], (1000, 2)),        # the whole frame
                    rng.normal([700, 400], [40, 90], (1000, 2))):   # an object in a corner
            labels = spatial_blocks(pts, 4)
            counts = np.bincount(labels, minlength=16)
            assert len(counts) == 16 and counts.max() - counts.min() <= 1
            lo = np.array([pts[labels == b].min(0) for b in range(16)])
            hi = np.array([pts[labels == b].max(0) for b in range(16)])
            for a in range(16):
                for b in range(a + 1, 16):                 # cells of a k-d split: no overlap
                    assert (hi[a] < lo[b]).any() or (hi[b] < lo[a]).any()

    def test_block_count_follows_the_samples(self):
        rng = np.random.default_rng(1)

        def check(n):
            J = rng.normal(size=(n, 1, 5))
            return check_blocks(J, rng.normal(size=(n, 1)), np.ones((n, 1, 1)),
                                rng.uniform(0, 100, (n, 2)), translation=True)
        assert check(8 * MIN_PER_BLOCK - 1) is None
        assert check(8 * MIN_PER_BLOCK).blocks == 8
        assert check(16 * MIN_PER_BLOCK).blocks == 16


def _general_trials(shared_px, trials, seed, sigma_px=0.1, cell_px=200.0):
    """estimate_general on one Section-V scene (N samples at focal F, principal point C) with
    sigma_px independent noise plus, in image 2, an offset of std shared_px common to each
    cell_px square; the correlation inflation off, so that the model knows only the first.
    -> (trials, 5): z^2 of R and T-hat under the reported bars, the widening, the block
    ratios^2 of R and T-hat."""
    rng = np.random.default_rng(seed)
    s = make_scene(N, (0.3, 1.0, 0.2), 6.0, (1.0, 0.2, -0.3), rounding=False, rng=rng)
    cal = Calibration(np.array([[F, 0, C], [0, F, C], [0, 0, 1]]), np.zeros(5), 2000, 2000)
    cell = np.unique(np.floor(s.x1_n * F / cell_px), axis=0, return_inverse=True)[1].ravel()
    eye = np.broadcast_to(np.eye(2), (N, 2, 2)).copy()
    opts = RunOptions(correlated_noise=False)
    out = []
    for _ in range(trials):
        x1 = s.x1_n + rng.normal(0, sigma_px / F, (N, 2))
        x2 = (s.x2_n + rng.normal(0, sigma_px / F, (N, 2))
              + rng.normal(0, shared_px / F, (cell.max() + 1, 2))[cell])
        kept = ConsistentSamples(idx=np.arange(N), x1_px=x1 * F + C, x2_px=x2 * F + C, x1_n=x1,
                                 x2_n=x2, essential=np.ones(N, bool), cov1_px=eye, cov2_px=eye)
        est = estimate_general(kept, N, cal, cal, opts, 1e-3, None, NO_STD)
        c = est.noise.check
        out.append(((rotation_error_deg(est.motion.R, s.R) / est.errors.rotation_std_deg) ** 2,
                    (translation_error_deg(est.motion.T, s.T)
                     / est.errors.translation_direction_std_deg) ** 2,
                    c.widening, c.rotation_ratio ** 2, c.translation_ratio ** 2))
    return np.array(out)


class TestGeneralPath:
    def test_model_right_blocks_agree_and_bars_kept(self):
        a = _general_trials(0.0, 80, seed=2)
        assert 0.8 < a[:, 3].mean() < 1.2 and 0.8 < a[:, 4].mean() < 1.2
        # ~2 % of fits widened (two quantities at 1 % each); 8 of 80 is beyond 4 std of that
        assert np.sum(a[:, 2] > 1) <= 8
        assert 0.75 < a[:, 0].mean() < 1.3 and 0.75 < a[:, 1].mean() < 1.3

    def test_shared_errors_measured_and_bars_widened(self):
        a = _general_trials(0.1, 80, seed=3)
        raw_r, raw_t = a[:, 0] * a[:, 2], a[:, 1] * a[:, 2]       # z^2 under the model's bars
        assert raw_r.mean() > 2.0 and raw_t.mean() > 2.0          # the model: too small
        # the blocks measure the actual variance over the model's (first order, so 25 %)
        assert a[:, 3].mean() == pytest.approx(raw_r.mean(), rel=0.25)
        assert a[:, 4].mean() == pytest.approx(raw_t.mean(), rel=0.25)
        assert np.mean(a[:, 2] > 1) > 0.4
        assert a[:, 0].mean() < 0.65 * raw_r.mean() and a[:, 1].mean() < 0.65 * raw_t.mean()


class TestPlanarFit:
    def test_transfer_residuals_blocks_average_their_expectation(self):
        rng = np.random.default_rng(4)
        s = make_pixel_scene(rng, "planar", n=N, sigma_px=0.0)
        H = s.R + np.outer(s.T, s.normal) / 10.0
        sd = 0.5 / F_PX
        ratios = []
        for _ in range(60):
            x1 = s.x1 + rng.normal(0, sd, s.x1.shape)
            x2 = s.x2 + rng.normal(0, sd, s.x2.shape)
            pm = planar_motion(x1, x2, H)
            c = transfer_check(*planar_linearization(x1, x2, pm), pm.residuals, sd ** 2 * np.eye(2),
                               sd ** 2 * np.eye(2), x1 * F_PX, translation=True)
            ratios.append((c.rotation_ratio ** 2, c.translation_ratio ** 2, c.widening))
        a = np.array(ratios)
        # 60 trials: the mean's std ~0.05; 4-5 of them
        assert 0.77 < a[:, 0].mean() < 1.23 and 0.77 < a[:, 1].mean() < 1.23
        assert np.sum(a[:, 2] > 1) <= 6


def test_no_check_where_the_model_predicts_no_scatter():
    """Zero noise in the model (S = 0): no ratio exists, so no check (report.json's strict
    JSON has no NaN to write)."""
    rng = np.random.default_rng(5)
    J = rng.normal(size=(200, 1, 5))
    assert check_blocks(J, rng.normal(size=(200, 1)), np.zeros((200, 1, 1)),
                        rng.uniform(0, 100, (200, 2)), translation=True) is None

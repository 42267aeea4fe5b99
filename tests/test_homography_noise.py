"""The planar and pure-rotation paths under the general path's noise model: the calibration
share (implicit function theorem at the transfer-error optimum), per-point structure-tensor
shapes with sigma fitted to the transfer residuals, and the residuals' spatial correlation.
Every covariance against Monte Carlo, every Jacobian against finite differences."""

from dataclasses import replace

import cv2
import numpy as np

from twoview_cli.calibration import Calibration
from twoview_cli.calibration.uncertainty import calibration_inputs, intrinsics, with_intrinsics
from twoview_cli.configuration import ConfigurationEvidence, ConfigurationOptions
from twoview_cli.estimation import ConsistentSamples, IntrinsicsStd, estimate_homography
from twoview_cli.motion.linalg import homogeneous, rotation_log
from twoview_cli.motion.homography import calibration_sensitivity
from twoview_cli.motion.planar import (planar_calibration_covariance, planar_covariance,
                                       planar_linearization, planar_motion)
from twoview_cli.motion.pure_rotation import (rotation_calibration_covariance,
                                              rotation_linearization, rotation_motion)
from twoview_cli.noise import (correlation_inflation, on_grid, scattered_inflation,
                               transfer_inflation, transfer_structure_noise)
from twoview_cli.run_options import RunOptions
from twoview_cli.synthetic import rotation_matrix

F, W, H_IMG = 800.0, 1000, 800
R0 = rotation_matrix((0.2, 1.0, 0.1), 6.0)
T0 = np.array([1.2, 0.2, 0.3])
N0 = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
DIST = np.array([-0.12, 0.05, 0.001, -0.0005, 0.0])


def _camera(dist=DIST):
    K = np.array([[F, 0, 505.0], [0, F * 1.01, 395.0], [0, 0, 1]])
    return Calibration(K=K, dist=np.asarray(dist, float), width=W, height=H_IMG)


def _grid_points(gx, gy):
    u, v = np.meshgrid(np.linspace(-0.5, 0.5, gx), np.linspace(-0.4, 0.4, gy))
    return np.column_stack([u.ravel(), v.ravel()])


def _pixels(cal, x_n):
    p, _ = cv2.projectPoints(homogeneous(x_n), np.zeros(3), np.zeros(3), cal.K, cal.dist)
    return p.reshape(-1, 2)


def _scene(kind, gx=30, gy=20, d=5.0):
    """Exact calibrated correspondences of a plane n . X = d (or a pure rotation) on a grid."""
    x1 = _grid_points(gx, gy)
    Hn = R0 + np.outer(T0, N0) / d if kind == "planar" else R0
    y = homogeneous(x1) @ Hn.T
    return x1, y[:, :2] / y[:, 2:], Hn


def _fit(kind, x1, x2, H):
    return planar_motion(x1, x2, H) if kind == "planar" else rotation_motion(x1, x2, H)


def _params(kind, base, m):
    """The fit m's refinement coordinates around base: omega (left), then T-hat's tangent."""
    w = rotation_log(m.R @ base.R.T)
    if kind != "planar":
        return w
    from twoview_cli.motion.refine import tangent_basis
    return np.concatenate([w, tangent_basis(base.T).T @ (m.T - base.T)])


class TestCalibrationSensitivity:
    """dp/dk by the implicit function theorem against re-fitting with perturbed intrinsics."""

    def _check_fd(self, kind, linearization):
        cal = _camera()
        x1, x2, Hn = _scene(kind)
        p1, p2 = _pixels(cal, x1), _pixels(cal, x2)
        base = _fit(kind, cal.undistort(p1), cal.undistort(p2), Hn)
        d1, d2, _ = calibration_inputs(cal, cal, np.ones(9), None, p1, p2)
        J, G = linearization(cal.undistort(p1), cal.undistort(p2), base)
        D = calibration_sensitivity(J, G, d1, d2)
        k0 = intrinsics(cal)
        for j in range(9):
            h = 1e-3 * max(abs(k0[j]), 1.0) if j < 4 else 1e-5
            fits = []
            for s in (1, -1):
                k = k0.copy()
                k[j] += s * h
                c = with_intrinsics(cal, k)
                fits.append(_params(kind, base, _fit(kind, c.undistort(p1), c.undistort(p2), Hn)))
            fd = (fits[0] - fits[1]) / (2 * h)
            np.testing.assert_allclose(D[:len(fd), j], fd, rtol=1e-3, atol=1e-4 * np.abs(fd).max())

    def test_planar_matches_finite_differences(self):
        self._check_fd("planar", planar_linearization)

    def test_rotation_matches_finite_differences(self):
        self._check_fd("rotation", rotation_linearization)

    def _check_mc(self, kind, calib_cov, rng):
        cal = _camera()
        x1, x2, Hn = _scene(kind, 16, 10)
        p1, p2 = _pixels(cal, x1), _pixels(cal, x2)
        base = _fit(kind, cal.undistort(p1), cal.undistort(p2), Hn)
        std = np.array([4.0, 4.0, 3.0, 3.0, 0.01, 0.01, 0.0005, 0.0005, 0.0])
        d1, d2, cov_k = calibration_inputs(cal, cal, std, None, p1, p2)
        pred = calib_cov(cal.undistort(p1), cal.undistort(p2), base, d1, d2, cov_k)
        k0, out = intrinsics(cal), []
        for _ in range(250):         # 250 draws: each std within ~4.5 % (1 / sqrt(2 * 250))
            c = with_intrinsics(cal, k0 + rng.normal(size=len(k0)) * std)
            out.append(_params(kind, base, _fit(kind, c.undistort(p1), c.undistort(p2), Hn)))
        n = len(out[0])
        # omega as a left perturbation: pred.cov_p[:3, :3]; T's tangent: cov_p[3:5, 3:5]
        np.testing.assert_allclose(np.std(out, axis=0), np.sqrt(np.diag(pred.cov_p)[:n]),
                                   rtol=0.15)

    def test_planar_matches_monte_carlo(self):
        self._check_mc("planar", planar_calibration_covariance, np.random.default_rng(1))

    def test_rotation_matches_monte_carlo(self):
        self._check_mc("rotation", rotation_calibration_covariance, np.random.default_rng(2))


def _smooth_noise(rng, gx, gy, k):
    """Unit-variance noise (gx * gy, 2) on the grid, correlated over a (2k+1)^2 box."""
    w = rng.normal(size=(gy + 2 * k, gx + 2 * k, 2)).astype(np.float32)
    b = cv2.blur(w, (2 * k + 1, 2 * k + 1), borderType=cv2.BORDER_CONSTANT)
    return b[k:gy + k, k:gx + k].reshape(-1, 2).astype(float) * (2 * k + 1)


class TestCorrelationInflation:
    """The 2-D lag sum against the Monte Carlo spread of the planar fit under correlated noise."""

    def _mc(self, rng, k, trials):
        gx, gy = 30, 20
        x1, x2, Hn = _scene("planar", gx, gy)
        s = 0.5 / F
        base = planar_motion(x1, x2, Hn)
        used = np.ones(gx * gy, bool)
        cells = np.column_stack([np.arange(gx * gy) % gx, np.arange(gx * gy) // gx]) + 0.5
        out, infl = [], []
        for _ in range(trials):
            a = x1 + s * _smooth_noise(rng, gx, gy, k)
            b = x2 + s * _smooth_noise(rng, gx, gy, k)
            m = planar_motion(a, b, Hn)
            out.append(_params("planar", base, m))
            infl.append(transfer_inflation(m.residuals, used, (gx, gy), cells, (gx, gy)))
        cov = planar_covariance(x1, x2, base, sigma=s)
        ratio = np.var(out, axis=0) / np.diag(cov.cov_p)[:5]
        return float(np.mean(ratio)), float(np.mean(infl))

    def test_correlated_noise_is_widened_as_measured(self):
        # 150 trials: each variance ratio within ~12 %, their mean over 5 parameters ~6 %;
        # a 3 x 3 box gives a true factor near 9 (7-8 after the fit and the grid's edges),
        # the old axis-only sum gave 5
        ratio, infl = self._mc(np.random.default_rng(3), 1, 150)
        assert abs(infl / ratio - 1) < 0.2, (ratio, infl)

    def test_independent_noise_is_not_widened(self):
        ratio, infl = self._mc(np.random.default_rng(4), 0, 60)
        assert abs(ratio - 1) < 0.25 and infl < 1.3, (ratio, infl)


class TestScatteredInflation:
    """Samples that are not one per grid cell (spread samples, SIFT tracks): the same widening,
    measured over the pairs within the grid's reach, against the Monte Carlo spread."""

    STEP = 10.0                                  # pixels per grid spacing

    def _mc(self, rng, k, trials, n=500):
        gx, gy = 30, 20
        size = (gx * self.STEP, gy * self.STEP)                  # pixels, STEP per spacing
        px = rng.uniform(0, 1, (n, 2)) * np.array(size)
        x1 = px / size[0] - np.array([0.5, 0.5 * size[1] / size[0]])   # calibrated, |x| <= 1/2
        y = homogeneous(x1) @ (R0 + np.outer(T0, N0) / 5.0).T
        x2, Hn = y[:, :2] / y[:, 2:], R0 + np.outer(T0, N0) / 5.0
        s, box = 0.5 / F, int((2 * k + 1) * self.STEP)
        ij = np.round(px).astype(int)
        shape = (ij[:, 1].max() + 1, ij[:, 0].max() + 1)

        def field():                             # unit variance, correlated over the box
            w = rng.normal(size=(*shape, 2)).astype(np.float32)
            b = cv2.blur(w, (box, box), borderType=cv2.BORDER_REFLECT) * box if k else w
            return b[ij[:, 1], ij[:, 0]].astype(float)
        base = planar_motion(x1, x2, Hn)
        used = np.ones(n, bool)
        out, infl = [], []
        for _ in range(trials):
            m = planar_motion(x1 + s * field(), x2 + s * field(), Hn)
            out.append(_params("planar", base, m))
            infl.append(transfer_inflation(m.residuals, used, (gx, gy), px, size))
        cov = planar_covariance(x1, x2, base, sigma=s)
        ratio = np.var(out, axis=0) / np.diag(cov.cov_p)[:5]
        return float(np.mean(ratio)), float(np.mean(infl))

    def test_correlated_noise_is_widened_as_measured(self):
        # 150 trials, as the grid's test: the mean variance ratio over 5 parameters to ~6 %;
        # 500 random samples in a 30 x 20 grid's area, correlated over 3 x 3 spacings
        ratio, infl = self._mc(np.random.default_rng(13), 1, 150)
        assert ratio > 2 and abs(infl / ratio - 1) < 0.2, (ratio, infl)

    def test_independent_noise_is_not_widened(self):
        ratio, infl = self._mc(np.random.default_rng(14), 0, 60)
        assert abs(ratio - 1) < 0.25 and infl < 1.3, (ratio, infl)

    def test_on_a_full_grid_it_is_the_grids_estimate(self):
        rng = np.random.default_rng(16)
        gx, gy = 40, 30
        cells = (np.column_stack([np.arange(gx * gy) % gx, np.arange(gx * gy) // gx]) + 0.5) * 10
        used = np.ones(gx * gy, bool)
        for k, expected in ((0, 1.0), (1, 9.0)):       # box (2k+1)^2: factor ~(2k+1)^2
            f = _smooth_noise(rng, gx, gy, k)[:, 0]
            grid = correlation_inflation(f, used, (gx, gy))
            scattered = scattered_inflation(f, cells, 10.0, (gx * 10, gy * 10))
            assert abs(scattered / grid - 1) < 0.1 and abs(grid / expected - 1) < 0.35, (k, grid, scattered)

    def test_grid_samples_are_told_from_scattered_ones(self):
        gx, gy = 6, 4
        i = np.arange(gx * gy)
        cells = np.column_stack([i % gx + 0.3, i // gx + 0.7]) * 10.0
        used = np.ones(gx * gy, bool)
        assert on_grid(cells, used, (gx, gy), (60, 40))
        used[5] = False                          # a cell without its sample: still the grid
        assert on_grid(cells[used], used, (gx, gy), (60, 40))
        assert not on_grid(cells[::-1], np.ones(gx * gy, bool), (gx, gy), (60, 40))
        assert not on_grid(cells[:-1], np.ones(gx * gy - 1, bool), (gx, gy), (60, 40))


class TestTransferStructureNoise:
    def test_recovers_sigma_under_anisotropic_per_point_noise(self):
        rng = np.random.default_rng(5)
        cal = _camera(np.zeros(5))
        x1, x2, Hn = _scene("planar", 40, 30)
        n = len(x1)
        A = rng.normal(size=(n, 2, 2)) * rng.uniform(0.3, 2.0, (n, 1, 1))
        shapes1 = A @ A.transpose(0, 2, 1) + 0.1 * np.eye(2)
        shapes2 = shapes1[::-1].copy()
        sigma_px = 0.7
        def draw(c):
            return np.einsum("nij,nj->ni", np.linalg.cholesky(c), rng.normal(size=(n, 2)))
        a = x1 + sigma_px * draw(shapes1) / F * np.array([1, 1 / 1.01])
        b = x2 + sigma_px * draw(shapes2) / F * np.array([1, 1 / 1.01])
        m = planar_motion(a, b, Hn)
        noise = transfer_structure_noise(a, b, m.H, shapes1, shapes2, cal, cal, "auto", 1.0, 8)
        # 2n = 2400 independent constraints: sigma within ~1.5 % (1 / sqrt(2 * 2400))
        assert abs(noise.sigma_px / sigma_px - 1) < 0.06, noise.sigma_px
        assert noise.kind == "structure" and noise.cov1_n.shape == (n, 2, 2)


def _consistent(cal, x1, x2, rng, sigma_px, shapes):
    n = len(x1)
    p1, p2 = _pixels(cal, x1), _pixels(cal, x2)
    c = np.linalg.cholesky(shapes)
    p1 = p1 + sigma_px * np.einsum("nij,nj->ni", c, rng.normal(size=(n, 2)))
    p2 = p2 + sigma_px * np.einsum("nij,nj->ni", c[::-1], rng.normal(size=(n, 2)))
    return ConsistentSamples(idx=np.arange(n), x1_px=p1, x2_px=p2, x1_n=cal.undistort(p1),
                             x2_n=cal.undistort(p2), essential=np.ones(n, bool), cov1_px=shapes,
                             cov2_px=shapes[::-1].copy())


def _evidence(Hn, n, kind="planar"):
    return ConfigurationEvidence(configuration=kind, H=Hn, homography_inliers=np.ones(n, bool),
                                 n_E_inliers=n, n_H_inliers=n, h_e_ratio=1.0,
                                 homography_parallax_px=0.0, median_parallax_px=0.0,
                                 threshold_px=1.0, focal_px=F, options=ConfigurationOptions())


class TestEstimateHomography:
    """The whole planar path: per-point noise, its sigma, the calibration share, and what the
    estimate records as used."""

    def test_structure_noise_and_calibration_share_match_monte_carlo(self):
        rng = np.random.default_rng(6)
        cal = _camera()
        gx, gy = 16, 10
        x1, x2, Hn = _scene("planar", gx, gy)
        n = len(x1)
        shapes = np.einsum("n,ij->nij", rng.uniform(0.3, 3.0, n), [[1.0, 0.4], [0.4, 0.6]])
        std = np.array([1.0, 1.0, 0.7, 0.7, 0.002])
        opts = RunOptions(grid=(gx, gy), noise="structure", correlated_noise=False)
        k0, out, pred = intrinsics(cal), [], []
        for _ in range(150):     # 150 trials: each std within ~6 %
            c = with_intrinsics(cal, k0 + np.concatenate([rng.normal(size=5) * std, np.zeros(4)]))
            kept = _consistent(cal, x1, x2, rng, 1.0, shapes)
            kept = ConsistentSamples(**{**kept.__dict__, "x1_n": c.undistort(kept.x1_px),
                                        "x2_n": c.undistort(kept.x2_px)})
            est = estimate_homography(kept, n, cal, cal, opts, 1e-3, F, _evidence(Hn, n),
                                      IntrinsicsStd(std, None, True))
            out.append(np.concatenate([rotation_log(est.motion.R @ R0.T), est.motion.T]))
            pred.append([est.errors.rotation_std_deg, est.errors.translation_direction_std_deg])
        out = np.asarray(out)
        rot = np.degrees(np.sqrt(np.sum(np.var(out[:, :3], axis=0))))
        tra = np.degrees(np.sqrt(np.sum(np.var(out[:, 3:], axis=0))))
        np.testing.assert_allclose([rot, tra], np.mean(pred, axis=0), rtol=0.15)
        assert est.noise.kind == "structure"
        # both shares matter here: dropping either leaves the prediction short
        share = [est.calibration_errors.rotation_std_deg, est.noise_errors.rotation_std_deg]
        assert min(share) > 0.3 * max(share), share

    def test_records_what_was_used(self):
        rng = np.random.default_rng(7)
        cal = _camera(np.zeros(5))
        gx, gy = 20, 12
        x1, x2, Hn = _scene("rotation", gx, gy)
        n = len(x1)
        kept = _consistent(cal, x1, x2, rng, 0.5, np.tile(np.eye(2), (n, 1, 1)))
        opts = RunOptions(grid=(gx, gy), noise="structure", correlated_noise=True)
        est = estimate_homography(kept, n, cal, cal, replace(opts, noise="isotropic"), 1e-3, F,
                                  _evidence(Hn, n, "pure_rotation"))
        assert est.noise.kind == "isotropic" and not est.warnings
        assert est.calibration_errors is None and est.noise.inflation >= 1.0
        est = estimate_homography(kept, n + 1, cal, cal, opts, 1e-3, F,
                                  _evidence(Hn, n, "pure_rotation"))
        # not one sample per cell: the correlation is still measured (scattered_inflation),
        # near 1 for this independent noise, and nothing to warn about
        assert est.noise.kind == "structure" and abs(est.noise.inflation - 1.0) < 0.3
        assert not est.warnings
        est = estimate_homography(kept, n, cal, cal, replace(opts, loss="cauchy"), 1e-3, F,
                                  _evidence(Hn, n, "pure_rotation"))
        assert any("--loss cauchy" in w for w in est.warnings)

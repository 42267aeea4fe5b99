"""Triplet closure: the propagation against finite differences and Monte Carlo, and the whole
chain (refined estimates and their covariances) against chi-square."""

import dataclasses
import math

import numpy as np
import pytest

from twoview_cli.closure import (PairEstimate, calibration_curve, chi2_3_quantile, chi2_3_sf,
                                 close_triplet, coplanarity_gradients, rotation_closure)
from twoview_cli.motion import estimate_motion
from twoview_cli.motion.linalg import homogeneous, rotation_exp, skew
from twoview_cli.motion.refine import refine_motion, refine_rt
from twoview_cli.motion.refined_covariance import refined_covariance
from twoview_cli.synthetic import rotation_matrix


def three_views(rng):
    """World-to-camera (R_k, t_k) of three cameras around a cloud of points at z ~ 10."""
    poses = [(np.eye(3), np.zeros(3))]
    for k in (1, 2):
        R = rotation_matrix(rng.normal(size=3), rng.uniform(3, 8) * k)
        poses.append((R, rng.normal(scale=1.0, size=3) + [k * 1.5, 0.3 * k, 0]))
    return poses


def relative(poses, i, j):
    (Ri, ti), (Rj, tj) = poses[i], poses[j]
    R = Rj @ Ri.T
    T = tj - R @ ti
    return R, T / np.linalg.norm(T)


def random_cov(rng, scale):
    A = rng.normal(size=(5, 5)) * scale
    return A @ A.T


def pair_with_cov(R, T, rng, scale):
    """A PairEstimate with a random 5-dof covariance (omega 3, tangent of T 2)."""
    C = random_cov(rng, scale)
    B = np.linalg.svd(T[None, :])[2][1:].T
    D = np.zeros((6, 5))
    D[:3, :3], D[3:, 3:] = np.eye(3), B
    full = D @ C @ D.T
    return PairEstimate(R=R, T=T, cov_omega=full[:3, :3], cov_T=full[3:, 3:],
                        cov_omega_T=full[:3, 3:]), C, B


def perturbed(p, B, z):
    """p moved by z (5,) = (omega, tangent step of T-hat in the basis B (3, 2))."""
    T = p.T + B @ z[3:]
    return PairEstimate(R=p.R @ rotation_exp(z[:3]), T=T / np.linalg.norm(T), cov_omega=p.cov_omega,
                        cov_T=p.cov_T, cov_omega_T=p.cov_omega_T)


class TestChi2:
    @pytest.mark.parametrize("x, sf", [(0.0, 1.0), (0.584, 0.90), (2.366, 0.50), (7.815, 0.05),
                                       (11.345, 0.01)])
    def test_table_values(self, x, sf):
        assert abs(chi2_3_sf(x) - sf) < 1e-3

    def test_quantile_inverts(self):
        for p in (0.05, 0.5, 0.95):
            assert abs(1 - chi2_3_sf(chi2_3_quantile(p)) - p) < 1e-9

    def test_calibration_curve_diagonal_for_chi2_samples(self):
        d = np.random.default_rng(0).chisquare(3, size=4000)
        c = calibration_curve(d)
        assert np.median(np.array(c["observed"]) / np.maximum(c["expected"], 1e-9)) == pytest.approx(1, abs=0.05)


class TestPropagation:
    def test_exact_triplet_closes(self):
        poses = three_views(np.random.default_rng(1))
        ps = [PairEstimate(*relative(poses, i, j), np.eye(3), np.eye(3), np.zeros((3, 3)))
              for i, j in ((0, 1), (1, 2), (0, 2))]
        r = close_triplet(*ps)
        assert r.angle_deg < 1e-12 and abs(r.coplanarity) < 1e-12

    def test_coplanarity_gradients_match_finite_differences(self):
        rng = np.random.default_rng(2)
        poses = three_views(rng)
        ps = [PairEstimate(*relative(poses, i, j), np.eye(3), np.eye(3), np.zeros((3, 3)))
              for i, j in ((0, 1), (1, 2), (0, 2))]
        _, g = coplanarity_gradients(*ps)
        h = 1e-6
        for k, name in enumerate(("01", "12", "02")):
            for d in range(6):
                def s_at(eps):
                    q = list(ps)
                    e = np.zeros(6)
                    e[d] = eps
                    T = q[k].T + e[3:]          # a tangent step is a step along e projected
                    q[k] = PairEstimate(q[k].R @ rotation_exp(e[:3]), T, *(np.eye(3),) * 2, np.zeros((3, 3)))
                    return coplanarity_gradients(*q)[0]
                num = (s_at(h) - s_at(-h)) / (2 * h)
                ana = np.concatenate(g[name])[d]
                assert abs(num - ana) < 1e-7, (name, d, num, ana)

    def test_covariances_match_monte_carlo(self):
        """Sizing (conftest): a 3x3 covariance (r = tr(C)^2 / ||C||^2 <= 3) from N draws has
        Frobenius sigma <= sqrt((1 + 3) / N); a 10 % std error (0.21) at a 3-sigma tolerance
        needs N >= 489 x 4 = 1960: N = 2000, sigma = 0.045, tolerance 3 sigma = 0.134.  The
        coplanarity std (1 dof): relative sigma 1 / sqrt(2 N) = 0.016, tolerance 3 sigma =
        0.047, which a 10 % std error (0.10 >= 0.047 + 1.645 sigma) exceeds with 95 % power.
        (Was 4000 draws, tolerances 0.15 / 0.15: the coplanarity's could not see 10 %.)
        Seeds 0-5 at N = 2000: distances 0.021-0.057, |std ratio - 1| <= 0.031."""
        N = 2000
        rng = np.random.default_rng(3)
        poses = three_views(rng)
        pcs = [pair_with_cov(*relative(poses, i, j), rng, 2e-3) for i, j in ((0, 1), (1, 2), (0, 2))]
        ps = [p for p, _, _ in pcs]
        c0, cov = rotation_closure(*ps)
        pred_s = close_triplet(*ps).coplanarity_std
        draws = [rng.multivariate_normal(np.zeros(5), C, size=N) for _, C, _ in pcs]
        vecs, ss = [], []
        for k in range(N):
            q = [perturbed(p, B, z[k]) for (p, _, B), z in zip(pcs, draws)]
            vecs.append(rotation_closure(*q)[0])
            ss.append(coplanarity_gradients(*q)[0])
        emp = np.cov(np.array(vecs).T)
        assert np.linalg.norm(emp - cov) / np.linalg.norm(cov) < 3 * np.sqrt(4 / N)
        assert abs(np.std(ss) / pred_s - 1) < 3 / np.sqrt(2 * N)


def local_refinement(x1, x2):
    """The linear solution of x1, x2 (N, 2) refined by refine_rt from that start alone, as a
    MotionResult with the refined R, T-hat and E = [T]x R (refined_covariance reads those)."""
    lin = estimate_motion(x1, x2)
    R, T, _, _ = refine_rt(homogeneous(x1), homogeneous(x2), lin.R, lin.T)
    return dataclasses.replace(lin, R=R, T=T, E=skew(T) @ R)


class TestEstimatedChain:
    def test_refined_estimates_close_like_chi2(self):
        """Three views of one scene, each pair matched with its own noise (independent pairs, as
        the closure test assumes: observations shared between pairs correlate their errors and
        make the closure smaller than predicted) and refined with its own covariance: the
        Mahalanobis distances of the rotation closure follow chi2(3) (mean 3, 95% within the
        95% quantile) and the coplanarity z-scores are standard normal.

        Sizing (conftest): mean(m2) / 3 of 150 chi2(3) draws has std sqrt(2 / 450) = 0.067,
        the tolerance 0.2 is 3 sigma; std(z) of 150 normals has relative std 1 / sqrt(300) =
        0.058, 0.2 is 3.5 sigma.  They detect 20 % errors in a variance, not 10 % (that needs
        N >= 1440 triplets, 4300 refinements): the closure's covariance algebra itself is
        checked to 15 % by TestPropagation's 4000 draws.

        Each pair is refined by LM from the linear start (local_refinement, test_refine.py's
        local_fit): refine_motion also runs LM from the pencil starts and keeps the lowest
        cost, 8x the time; on the first 5 triplets (15 pairs) it is checked to keep that same
        optimum, so the chain under test is the pipeline's."""
        rng = np.random.default_rng(4)
        sigma = 1e-3
        m2, z = [], []
        for trial in range(150):
            poses = three_views(rng)
            X = np.column_stack([rng.uniform(-4, 4, 80), rng.uniform(-3, 3, 80), rng.uniform(8, 14, 80)])
            proj = [(X @ R.T + t) for R, t in poses]
            proj = [P[:, :2] / P[:, 2:] for P in proj]
            ps = []
            for i, j in ((0, 1), (1, 2), (0, 2)):
                a, b = (proj[k] + rng.normal(scale=sigma, size=(80, 2)) for k in (i, j))
                ref = local_refinement(a, b)
                if trial < 5:
                    g = refine_motion(a, b, estimate_motion(a, b))
                    assert np.abs(g.rotvec - ref.rotvec).max() < 1e-7 and np.abs(g.T - ref.T).max() < 1e-7
                c = refined_covariance(a, b, ref, sigma=sigma)
                ps.append(PairEstimate(ref.R, ref.T, c.cov_omega, c.cov_T, c.cov_omega_T))
            r = close_triplet(*ps)
            m2.append(r.mahalanobis2)
            z.append(r.coplanarity / r.coplanarity_std)
        m2, z = np.array(m2), np.array(z)
        assert abs(np.mean(m2) / 3 - 1) < 0.2
        assert np.mean(m2 < chi2_3_quantile(0.95)) > 0.9
        assert abs(np.std(z) - 1) < 0.2
        assert math.isfinite(np.mean(z))

"""Section III error estimation: dense reference, finite differences, Monte Carlo, Figs. 7-8."""

import numpy as np
import pytest

from twoview_cli.errors import InputError
from twoview_cli.motion import estimate_motion, linear_solution, lt_solution, motion_from_linear
from twoview_cli.motion import covariance as cv
from twoview_cli.motion.linalg import eigvec_perturbation, homogeneous, sym_eig, vec
from twoview_cli.motion.quaternion import (b_matrix, fit_rotation, jacobian_R_q, jacobian_q_B,
                                           rotation_from_quaternion)
from twoview_cli.motion.weng1989 import design_matrix, solve_r, solve_ts
from twoview_cli.synthetic import make_scene

from conftest import actual_errors


#: Trials of TestMonteCarlo.test_predicted_std_matches_empirical (its docstring sizes them).
MC_TRIALS = 1100
#: Draws of TestMonteCarlo.test_rotvec_covariance (sized there).
ROTVEC_TRIALS = 1450


def ata_h_jacobians(X1, X2, h):
    """All four K_k of covariance.ata_h_jacobian stacked, (4, N, 9); X1, X2 (N, 3), h (9,)."""
    A = design_matrix(X1, X2)
    return np.stack([cv.ata_h_jacobian(A, X1, X2, h, k) for k in range(4)])


def relerr(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def dense_cov_h(x1, x2, h, w, H, sigma):
    """The paper's formulas taken literally: Gamma_A^T (9n x 9n, (3.21)-(3.22)), G_{A^T A}
    (81 x 9n, (3.28)), G_h (9 x 81, (3.24)): Gamma_h = D_h Gamma_A^T D_h^T (3.29)-(3.30).

    (3.22) as printed has X'X'^T in all three diagonal blocks; the third component of X is
    exact, so the third block is zero (derived from (3.20)); asserted below.
    """
    n = len(x1)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    A = design_matrix(X1, X2)
    J = np.diag([1.0, 1.0, 0.0])
    G_AT = np.zeros((9 * n, 9 * n))
    for i in range(n):
        u, v = x1[i]
        Xp = np.outer(X2[i], X2[i])
        P = np.zeros((9, 9))
        P[:3, :3] = P[3:6, 3:6] = Xp
        P += np.block([[u * u * J, u * v * J, u * J], [u * v * J, v * v * J, v * J], [u * J, v * J, J]])
        # the same block from (3.20) directly: d a_i / d(u, v, u', v')
        Ji = np.column_stack([np.kron(e, X2[i]) for e in np.eye(3)[:2]]
                             + [np.kron(X1[i], e) for e in np.eye(3)[:2]])
        np.testing.assert_allclose(P, Ji @ Ji.T, atol=1e-14)
        G_AT[9 * i:9 * i + 9, 9 * i:9 * i + 9] = sigma ** 2 * P
    G_AA = np.zeros((81, 9 * n))
    for i in range(9):           # block row i: column i of A^T A
        for j in range(n):       # block column j: column j of A^T (row j of A)
            blk = A[j, i] * np.eye(9)
            blk[:, i] += A[j]
            G_AA[9 * i:9 * i + 9, 9 * j:9 * j + 9] = blk
    G_h = eigvec_perturbation(w, H) @ np.kron(h[None, :], np.eye(9))
    D_h = G_h @ G_AA
    return D_h @ G_AT @ D_h.T


@pytest.fixture(params=[12, 100])
def noisy(request):
    s = make_scene(request.param, rng=np.random.default_rng(request.param))
    return s, linear_solution(s.x1_obs, s.x2_obs)


class TestDenseReference:
    @pytest.mark.parametrize("n", [9, 30, 200])
    def test_equals_literal_formula(self, n):
        s = make_scene(n, rng=np.random.default_rng(n))
        r = linear_solution(s.x1_obs, s.x2_obs)
        c = cv.motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma)
        ref = 2 * dense_cov_h(s.x1_obs, s.x2_obs, r.h, r.eigenvalues, r.eigenvectors, s.sigma)
        assert relerr(c.cov_E, ref) < 1e-10

    def test_per_point_covariances_match_isotropic(self, noisy):
        s, r = noisy
        a = cv.motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma)
        c = np.broadcast_to(s.sigma ** 2 * np.eye(2), (len(s.x1_obs), 2, 2))
        b = cv.motion_covariance(s.x1_obs, s.x2_obs, r, cov1=c, cov2=c)
        # the shared-covariance path factors the weights out: equal up to rounding
        assert relerr(b.cov_R, a.cov_R) < 1e-10

    def test_anisotropic_noise_changes_estimate(self, noisy):
        s, r = noisy
        a = cv.motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma)
        c = np.diag([4 * s.sigma ** 2, s.sigma ** 2])
        b = cv.motion_covariance(s.x1_obs, s.x2_obs, r, cov1=c, cov2=c)
        assert b.E_rel > 1.2 * a.E_rel

    def test_noise_model_required(self, noisy):
        s, r = noisy
        with pytest.raises(InputError, match="noise model"):
            cv.motion_covariance(s.x1_obs, s.x2_obs, r)

    def test_only_for_weng(self, noisy):
        s, _ = noisy
        with pytest.raises(InputError, match="Weng"):
            cv.motion_covariance(s.x1_obs, s.x2_obs, lt_solution(s.x1_obs, s.x2_obs), sigma=1e-3)


def fd(f, x, eps=1e-6):
    """Central finite differences of f at x (flat), columns d f / d x_k."""
    cols = []
    for k in range(x.size):
        d = np.zeros(x.size)
        d[k] = eps
        cols.append((f(x + d) - f(x - d)) / (2 * eps))
    return np.column_stack(cols)


def aligned(v, ref):
    return v if v @ ref >= 0 else -v


class TestJacobians:
    def test_h_wrt_A(self, noisy):
        s, r = noisy
        A = design_matrix(homogeneous(s.x1_obs), homogeneous(s.x2_obs))
        rng = np.random.default_rng(0)
        dA = rng.normal(size=A.shape)
        def h_of(t):
            w, H = sym_eig((A + t[0] * dA).T @ (A + t[0] * dA))
            return aligned(H[:, 0], r.h)
        num = fd(h_of, np.zeros(1), 1e-7)[:, 0]
        G_h = eigvec_perturbation(r.eigenvalues, r.eigenvectors)
        ana = G_h @ (A.T @ dA + dA.T @ A) @ r.h
        assert relerr(ana, num) < 1e-6

    def test_Ts_wrt_E(self, noisy):
        s, r = noisy
        def ts_of(e):
            w, H = sym_eig(e.reshape(3, 3, order="F") @ e.reshape(3, 3, order="F").T)
            return aligned(H[:, 0], r.T_s)
        assert relerr(cv.jacobian_T_E(r.E, r.T_s), fd(ts_of, vec(r.E))) < 1e-6

    @pytest.mark.parametrize("method", ["w", "e"])
    def test_q_wrt_B(self, noisy, method):
        s, r = noisy
        C, D = (np.eye(3), cv.w_matrix(r.E, r.T_s)) if method == "w" else (cv.skew(-r.T_s), r.E.T)
        B = b_matrix(C, D)
        w, H = sym_eig(B)
        q = aligned(H[:, 0], np.array([1.0, 0, 0, 0]))
        H[:, 0] = q
        def q_of(b):
            Bm = b.reshape(4, 4, order="F")
            return aligned(sym_eig(Bm)[1][:, 0], q)
        # perturb symmetrically: compare along symmetric directions
        rng = np.random.default_rng(1)
        dB = rng.normal(size=(4, 4))
        dB = dB + dB.T
        num = (q_of(vec(B + 1e-7 * dB)) - q_of(vec(B - 1e-7 * dB))) / 2e-7
        assert relerr(jacobian_q_B(q, w, H) @ vec(dB), num) < 1e-6

    @pytest.mark.parametrize("method", ["w", "e"])
    def test_q_and_R_wrt_E(self, noisy, method):
        s, r = noisy
        _, D_q, D_R = cv.jacobian_R_E(r.E, r.T_s, method)
        def R_of(e):
            E = e.reshape(3, 3, order="F")
            return vec(solve_r(E, aligned(solve_ts(E, homogeneous(s.x1_obs), homogeneous(s.x2_obs)), r.T_s), method)[0])
        assert relerr(D_R, fd(R_of, vec(r.E))) < 1e-6

    def test_R_wrt_q(self):
        q = np.random.default_rng(2).normal(size=4)
        q /= np.linalg.norm(q)
        assert relerr(jacobian_R_q(q), fd(lambda p: vec(rotation_from_quaternion(p)), q)) < 1e-6

    def test_B_identity_B1(self):
        rng = np.random.default_rng(3)
        C, D = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        R, q, _, _ = fit_rotation(C, D)
        assert np.isclose(np.linalg.norm(R @ C - D) ** 2, q @ b_matrix(C, D) @ q)

    @pytest.mark.parametrize("method", ["w", "e"])
    def test_end_to_end_image_coordinates(self, noisy, method):
        """x -> E, T-hat, R: analytic chain against finite differences of the whole algorithm."""
        s, _ = noisy
        x1, x2 = s.x1_obs, s.x2_obs
        r = linear_solution(x1, x2, rotation_method=method)
        T = motion_from_linear(x1, x2, r).T
        n = len(x1)
        DE = np.sqrt(2) * eigvec_perturbation(r.eigenvalues, r.eigenvectors) @ \
            ata_h_jacobians(homogeneous(x1), homogeneous(x2), r.h).transpose(2, 1, 0).reshape(9, 4 * n)
        D_T, _, D_R = cv.jacobian_R_E(r.E, r.T_s, method)
        def run(z):
            p = z.reshape(n, 4)
            rr = estimate_motion(p[:, :2], p[:, 2:], rotation_method=method)
            sgn = 1.0 if np.sum(rr.E * r.E) >= 0 else -1.0
            return np.concatenate([sgn * vec(rr.E), rr.T, vec(rr.R)])
        num = fd(run, np.column_stack([x1, x2]).ravel(), 1e-5)
        assert relerr(DE, num[:9]) < 1e-6
        assert relerr(D_T @ DE * np.sign(T @ r.T_s), num[9:12]) < 1e-6
        assert relerr(D_R @ DE, num[12:]) < 1e-6


class TestMonteCarlo:
    @pytest.mark.parametrize("method", ["w", "e"])
    @pytest.mark.parametrize("n", [12, 100])
    def test_predicted_std_matches_empirical(self, n, method):
        """Predicted std of E, T-hat, R, the angle and the direction against MC_TRIALS draws.

        Sized for a 10 % error in a std (std ratio 1.1; 1.21 in variance): an RMS from N
        draws of a k-dof quantity has relative std 1 / sqrt(2 k N); k = 1 (the angle) bounds
        all five.  Tolerance tau = 3 sigma (a right prediction fails 0.27 % of seeds) and 95 %
        power against 10 %: 0.10 - tau >= 1.645 sigma, so sigma <= 0.10 / 4.645 and
        N >= 1 / (2 * 0.02153^2) = 1079: N = 1100, tau = 3 / sqrt(2 * 1100) = 0.064 (was
        2000 draws at 0.15, which no 10 % error could fail).  The first-order bias here is
        below 2 % (seeds 0-3: |ratio - 1| <= 0.039 at N = 1100)."""
        rng = np.random.default_rng(7 + n)
        s = make_scene(n, rounding=False, rng=rng)
        sigma = 0.1 * 2 / 256
        r0 = estimate_motion(s.x1_n, s.x2_n, rotation_method=method)
        c = cv.motion_covariance(s.x1_n, s.x2_n, linear_solution(s.x1_n, s.x2_n, method), sigma=sigma)
        dE, dT, dR, dang, dir_ = [], [], [], [], []
        for _ in range(MC_TRIALS):
            r = estimate_motion(s.x1_n + rng.normal(scale=sigma, size=(n, 2)),
                                s.x2_n + rng.normal(scale=sigma, size=(n, 2)), rotation_method=method)
            sg = 1.0 if np.sum(r.E * r0.E) >= 0 else -1.0
            dE.append(np.sum((sg * r.E - r0.E) ** 2))
            dT.append(np.sum((r.T - r0.T) ** 2))
            dR.append(np.sum((r.R - r0.R) ** 2))
            dang.append(r.rotation_angle_deg - r0.rotation_angle_deg)
            dir_.append(np.degrees(np.arccos(np.clip(r.T @ r0.T, -1, 1))) ** 2)
        pairs = {
            "E": (np.sqrt(np.mean(dE)), np.sqrt(np.trace(c.cov_E))),
            "T": (np.sqrt(np.mean(dT)), np.sqrt(np.trace(c.cov_T))),
            "R": (np.sqrt(np.mean(dR)), np.sqrt(np.trace(c.cov_R))),
            "angle": (np.std(dang), c.rotation_angle_std_deg),
            "direction": (np.sqrt(np.mean(dir_)), c.translation_direction_std_deg),
        }
        for name, (emp, pred) in pairs.items():
            assert abs(pred / emp - 1) < 3 / np.sqrt(2 * MC_TRIALS), (name, emp, pred)

    def test_rotvec_covariance(self):
        rng = np.random.default_rng(11)
        s = make_scene(60, angle_deg=20.0, rounding=False, rng=rng)
        sigma = 0.1 * 2 / 256
        c = cv.motion_covariance(s.x1_n, s.x2_n, linear_solution(s.x1_n, s.x2_n), sigma=sigma)
        rv = np.array([estimate_motion(s.x1_n + rng.normal(scale=sigma, size=(60, 2)),
                                       s.x2_n + rng.normal(scale=sigma, size=(60, 2))).rotvec
                       for _ in range(ROTVEC_TRIALS)])
        emp = np.cov(rv.T)
        # sizing (conftest): r = tr^2 / ||C||^2 = 1.94 here; 95 % power against a 10 % std
        # error (0.21) at a 3-sigma tolerance needs N >= 489 (1 + r) = 1440: N = 1450 and
        # tolerance 3 sqrt((1 + r) / N) = 0.135 (was 2000 draws at 0.15)
        C = c.cov_rotvec
        r = np.trace(C) ** 2 / np.sum(C * C)
        assert relerr(C, emp) < 3 * np.sqrt((1 + r) / ROTVEC_TRIALS)


class TestFig8Statistics:
    #: Trials per point count n.  q = mean|estimated - actual| / mean(actual) of N trials has
    #: std sigma_1 / sqrt(N), sigma_1 = std(|d| - q a) / mean(a) (delta method); the bound
    #: must stand 3 sigma above q, so N >= (3 sigma_1 / (bound - q))^2.  Measured with 400
    #: trials per n (q, sigma_1 of the worst of E / T / R): n = 10: 0.61, 0.68 -> 525;
    #: n = 11: 0.55, 0.62 -> 146; n = 12: 0.54, 0.58 -> 113; n = 13-20: q <= 0.52,
    #: sigma_1 <= 0.47 -> at most 62, but the tails are heavy (100 trials gave 0.63 at
    #: n = 16, +2.7 sigma): 150 for every n >= 11.  n = 9 is heavy-tailed (q ~ 1.0, sigma_1 ~ 6.8 from a
    #: few near-degenerate draws): no N here makes its bound 1.2 a 3-sigma one; it keeps
    #: its 400 (the draws of n = 9 and the first 400 of n = 10 are those of the 4800-trial
    #: version, 400 per n, which this replaces).
    TRIALS = {9: 400, 10: 525, **{n: 150 for n in range(11, 21)}}

    def test_deviation_vs_actual(self, capsys):
        """Fig. 7/8 set-up with rounding, sigma^2 = p^2/12; TRIALS[n] trials per point count."""
        rng = np.random.default_rng(8)
        rows = []
        for n, trials in self.TRIALS.items():
            act, estimated = [], []
            for _ in range(trials):
                s = make_scene(n, rng=rng)
                sol = linear_solution(s.x1_obs, s.x2_obs)
                r = motion_from_linear(s.x1_obs, s.x2_obs, sol)
                c = cv.motion_covariance(s.x1_obs, s.x2_obs, sol, sigma=s.sigma)
                act.append(actual_errors(r, s))
                estimated.append((c.E_rel, c.T_rel, c.R_rel))
            act, estimated = np.array(act), np.array(estimated)
            rows.append((n, act.mean(0), np.abs(estimated - act).mean(0) / act.mean(0)))
        with capsys.disabled():
            print("\nFig. 8:  n  actual E/T/R            deviation / actual E/T/R")
            for n, a, q in rows:
                print(f"       {n:3d}  {a[0]:.4f} {a[1]:.4f} {a[2]:.4f}   {q[0]:.2f} {q[1]:.2f} {q[2]:.2f}")
        # n = 9 is heavy-tailed (near-degenerate draws); measured 0.68-1.0 depending on the seed.
        for n, _, q in rows:
            assert np.all(q <= (0.7 if n >= 10 else 1.2)), (n, q)


class TestDegeneracyIndicator:
    def estimate(self, s):
        return cv.motion_covariance(s.x1_obs, s.x2_obs, linear_solution(s.x1_obs, s.x2_obs), sigma=s.sigma)

    def test_well_conditioned_not_flagged(self):
        c = self.estimate(make_scene(100, rng=np.random.default_rng(1)))
        assert not c.degenerate and c.E_rel < 0.05

    def test_coplanar(self):
        rng = np.random.default_rng(2)
        P = np.column_stack([rng.uniform(-4, 4, 200), rng.uniform(-4, 4, 200), 11 + 0.002 * rng.uniform(-4, 4, 200)])
        s = make_scene(30, points=P)
        assert self.estimate(s).degenerate
        assert linear_solution(s.x1_obs, s.x2_obs).eigenvalue_ratio > 0.1

    def test_tiny_translation(self):
        c = self.estimate(make_scene(30, T=(0.005, -0.005, -0.03), rng=np.random.default_rng(3)))
        assert c.degenerate and c.T_rel > 0.1

    def test_narrow_field_of_view(self):
        """Fig. 15 direction: a narrower field of view (object moved away to fill it) confounds
        rotation about Y with translation along X."""
        kw = dict(n_points=12, axis=(0, 1, 0), T=(3.0, 0.0, 0.0))
        wide = self.estimate(make_scene(**kw, rng=np.random.default_rng(5)))
        narrow = self.estimate(make_scene(**kw, image_size=0.5, object_distance=44.0,
                                          rng=np.random.default_rng(5)))
        assert not wide.degenerate
        assert narrow.degenerate and narrow.E_rel > 4 * wide.E_rel

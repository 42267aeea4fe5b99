"""Triplet closure: a check of the estimated errors that needs no ground truth.

For views 0, 1, 2 the three pairwise estimates must close, ``R_02 = R_12 R_01``, and the three
translation directions must be coplanar (the three camera centres span a plane).  With each
estimate perturbed on the right, ``R_est = R exp([omega]_x)`` (MotionCovariance.cov_omega):

    R_12 exp(w12) R_01 exp(w01) exp(-w02) R_02^T
      = R_12 R_01 exp(R_01^T w12) exp(w01) exp(-w02) R_02^T          (adjoint of R_01^T)
      = exp([R_02 (R_01^T w12 + w01 - w02)]_x)                       (first order, R_12 R_01 = R_02)

so the closure vector ``c = log(R_12 R_01 R_02^T)`` has covariance
``R_02 (R_01^T S_12 R_01 + S_01 + S_02) R_02^T`` for independent pairs, and ``c^T S_c^-1 c`` is
chi-square with 3 degrees of freedom.

Translations: ``x_j = R_ij x_i + T_ij`` puts camera i's centre at T_ij in frame j, so the
baselines in frame 0 are ``a = R_01^T T_01``, ``b = R_02^T T_12``, ``c = R_02^T T_02``; their
triple product ``s = a . (b x c)`` vanishes, and its first-order std is a 1-dof normal test.
"""

import math
from dataclasses import dataclass

import numpy as np

from .motion.linalg import rotation_log


@dataclass(frozen=True)
class PairEstimate:
    """One pair's motion ``x_j = R x_i + T`` with its first-order covariances.

    R (3, 3); T (3,) unit; cov_omega (3, 3) of the right rotation perturbation (rad^2);
    cov_T (3, 3) of T-hat; cov_omega_T (3, 3): their cross-covariance E[omega dT^T] (zeros when
    unknown).
    """

    R: np.ndarray
    T: np.ndarray
    cov_omega: np.ndarray
    cov_T: np.ndarray
    cov_omega_T: np.ndarray


@dataclass(frozen=True)
class TripletClosure:
    """Closure of the estimates (0, 1), (1, 2), (0, 2).

    vector (3,) rad and cov (3, 3): the rotation closure and its predicted covariance;
    angle_deg = |vector|; std_deg = sqrt(trace cov) (= sqrt of the three pairs' squared
    rotation std); mahalanobis2 ~ chi2(3); p_value its upper tail.  coplanarity: the triple
    product of the unit baselines, coplanarity_std its first-order std, coplanarity_p the
    two-sided normal tail (NaN when the centres are (nearly) collinear, where the test says
    nothing).
    """

    vector: np.ndarray
    cov: np.ndarray
    angle_deg: float
    std_deg: float
    mahalanobis2: float
    p_value: float
    coplanarity: float
    coplanarity_std: float
    coplanarity_p: float


def chi2_3_sf(x: float) -> float:
    """Upper tail P(X > x) of the chi-square distribution with 3 degrees of freedom."""
    x = max(float(x), 0.0)
    return math.erfc(math.sqrt(x / 2)) + math.sqrt(2 * x / math.pi) * math.exp(-x / 2)


def chi2_3_quantile(p: float) -> float:
    """x with P(X <= x) = p for chi-square with 3 dof (bisection on chi2_3_sf; 0 < p < 1)."""
    lo, hi = 0.0, 100.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 1.0 - chi2_3_sf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)


def rotation_closure(p01: PairEstimate, p12: PairEstimate,
                     p02: PairEstimate) -> tuple[np.ndarray, np.ndarray]:
    """Closure vector ``log(R_12 R_01 R_02^T)`` (3,) and its first-order covariance (3, 3)."""
    c = rotation_log(p12.R @ p01.R @ p02.R.T)
    inner = p01.R.T @ p12.cov_omega @ p01.R + p01.cov_omega + p02.cov_omega
    return c, p02.R @ inner @ p02.R.T


def coplanarity_gradients(p01: PairEstimate, p12: PairEstimate, p02: PairEstimate
                          ) -> tuple[float, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """s = a . (b x c) and ds/d(omega, dT) of each pair: -> (s, {pair: (g_omega (3,), g_T (3,))}).

    With ``exp(-[w]_x) v ~ v - w x v`` and ``u . (w x v) = w . (v x u)``.
    """
    a, b, c = p01.R.T @ p01.T, p02.R.T @ p12.T, p02.R.T @ p02.T
    bc, ca, ab = np.cross(b, c), np.cross(c, a), np.cross(a, b)
    s = float(a @ bc)
    g = {"01": (-np.cross(a, bc), p01.R @ bc),
         "12": (np.zeros(3), p02.R @ ca),
         "02": (-(np.cross(b, ca) + np.cross(c, ab)), p02.R @ ab)}
    return s, g


def collinear(p01: PairEstimate, p12: PairEstimate, p02: PairEstimate,
              min_sin: float = 1e-3) -> bool:
    """The three baselines (nearly) on one line, where coplanarity says nothing: every pair of
    them closer than ``min_sin`` (sine of the angle)."""
    a, b, c = p01.R.T @ p01.T, p02.R.T @ p12.T, p02.R.T @ p02.T
    return max(np.linalg.norm(np.cross(u, v)) for u, v in ((a, b), (b, c), (c, a))) < min_sin


def _pair_var(p: PairEstimate, g_omega: np.ndarray, g_T: np.ndarray) -> float:
    return float(g_omega @ p.cov_omega @ g_omega + g_T @ p.cov_T @ g_T
                 + 2 * g_omega @ p.cov_omega_T @ g_T)


def close_triplet(p01: PairEstimate, p12: PairEstimate, p02: PairEstimate) -> TripletClosure:
    """Both closure tests of one triplet.  -> TripletClosure."""
    vec, cov = rotation_closure(p01, p12, p02)
    m2 = float(vec @ np.linalg.solve(cov, vec))
    s, g = coplanarity_gradients(p01, p12, p02)
    var = sum(_pair_var(p, *g[k]) for k, p in (("01", p01), ("12", p12), ("02", p02)))
    if var > 0 and not collinear(p01, p12, p02):
        std = math.sqrt(var)
        p_cop = math.erfc(abs(s) / std / math.sqrt(2))
    else:
        std, p_cop = float("nan"), float("nan")
    return TripletClosure(vector=vec, cov=cov, angle_deg=float(np.degrees(np.linalg.norm(vec))),
                          std_deg=float(np.degrees(np.sqrt(np.trace(cov)))), mahalanobis2=m2,
                          p_value=chi2_3_sf(m2), coplanarity=s, coplanarity_std=std,
                          coplanarity_p=p_cop)


def calibration_curve(mahalanobis2: np.ndarray) -> dict[str, list[float]]:
    """Observed against expected quantiles of chi2(3) for the triplets' Mahalanobis distances
    (a straight diagonal when the error bars are honest).  -> {"expected", "observed"}."""
    d = np.sort(np.asarray(mahalanobis2, float))
    n = len(d)
    expected = [chi2_3_quantile((k + 0.5) / n) for k in range(n)]
    return {"expected": expected, "observed": d.tolist()}

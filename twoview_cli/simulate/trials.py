"""Monte Carlo trials: every call simulate makes into the motion library is in this module
(``ESTIMATORS``, ``ALGORITHMS``, ``motion_covariance``, ``design_matrix``, ``translation_from_ratios``, and the
CRB experiment's ``estimate_motion`` / ``refine_motion``), so an API change there is adapted here
(fisher.py also takes ``tangent_basis`` from motion.refine).

Each trial function is a Unit worker ``worker(seed_seq, **kwargs)``: it seeds its own
``default_rng`` from the SeedSequence and returns plain arrays; an estimate that fails
(TwoviewError) leaves NaN.
"""

import numpy as np

from ..errors import TwoviewError
from ..metrics import rel_err_axis_angle, rel_err_depths, rel_err_E, rel_err_R, rel_err_T
from ..motion import ALGORITHMS, ESTIMATORS, LTSolution, estimate_motion
from ..motion.covariance import motion_covariance
from ..motion.refine import refine_motion
from ..motion.linalg import homogeneous
from ..motion.tsai_huang1984 import translation_from_ratios
from ..motion.weng1989 import design_matrix
from ..synthetic import make_scene
from .fisher import motion_bound

#: Per-trial metrics returned by :func:`trial_errors`, in this order.
METRICS = ("E", "T", "R", "depth", "axis", "angle")
#: Estimated errors (3.49)-(3.50) returned when ``covariance=True``.
ESTIMATED = ("E_est", "T_est", "R_est")
#: What a failed estimate raises: a typed error, or LAPACK giving up on a degenerate draw
#: (for instance an image so large that the design matrix overflows).
_FAILURES = (TwoviewError, np.linalg.LinAlgError)
#: Squared quantities of one CRB trial, in this order (the bounds and the estimators' errors).
CRB_SQUARES = ("crb_R", "crb_T", "linear_R", "linear_T", "refined_R", "refined_T")
#: The algorithms of the Tsai-Huang tables, in their CSV order.
TSAI_HUANG_ALGS = ("tsai-huang", "weng")


def _metrics(result, internals, scene) -> tuple:
    """The METRICS of one estimate (NaN where undefined).  The paper's L-T uses W (2.17) as its
    rotation, so its R errors are those of W (LTSolution), not of the nearest rotation."""
    R = internals.W if isinstance(internals, LTSolution) else result.R
    ax, an = rel_err_axis_angle(R, scene.R)
    return (rel_err_E(result.E, scene.E), rel_err_T(result.T, scene.T), rel_err_R(R, scene.R),
            rel_err_depths(result.depths, scene.depths), ax, an)


def trial_errors(seed_seq: np.random.SeedSequence, trials: int, scene: dict,
                 variants: tuple = (("weng", True),), covariance: bool = False) -> dict:
    """Run ``trials`` Section-V trials and measure the actual (and estimated) relative errors.

    scene: make_scene keyword arguments (n_points, axis, angle_deg, T, object_size, ...).
    variants: (algorithm, rounded) pairs estimated on the *same* scene: rounded=True uses the
      rounded observations, False the exact projections (Fig. 6's "no roundoff" curve).
    covariance: also compute the first-order estimated errors (3.49)-(3.50) of the first
      variant (must be ("weng", True) or ("weng", False)) with sigma = p / sqrt(12).
    Returns {"errors": (trials, len(variants), len(METRICS)), "estimated": (trials, 3) or None};
    an estimate that fails (TwoviewError) leaves NaN.
    """
    rng = np.random.default_rng(seed_seq)
    errs = np.full((trials, len(variants), len(METRICS)), np.nan)
    estimated = np.full((trials, len(ESTIMATED)), np.nan) if covariance else None
    with np.errstate(all="ignore"):             # silent: a degenerate draw shows as NaN / inf
        for t in range(trials):
            s = make_scene(rng=rng, **scene)
            for j, (alg, rounded) in enumerate(variants):
                x1, x2 = (s.x1_obs, s.x2_obs) if rounded else (s.x1_n, s.x2_n)
                try:
                    r, internals = ESTIMATORS[alg].solve(x1, x2, 1e-9, "w")
                except _FAILURES:
                    continue
                errs[t, j] = _metrics(r, internals, s)
                if covariance and j == 0:
                    try:
                        c = motion_covariance(x1, x2, internals, sigma=s.sigma)
                    except _FAILURES:
                        continue
                    estimated[t] = (c.E_rel, c.T_rel, c.R_rel)
    return {"errors": errs, "estimated": estimated}


def _e9(E: np.ndarray) -> np.ndarray:
    return E / E[2, 2]


def translation_ratios(T: np.ndarray) -> np.ndarray:
    """(dx/dz, dy/dz) (2,) of a translation (3,); infinite when T_z = 0."""
    with np.errstate(divide="ignore", invalid="ignore"):     # T_z = 0: infinite ratios, infinite error
        return np.array([T[0] / T[2], T[1] / T[2]])


def perturbed_trials(seed_seq: np.random.SeedSequence, trials: int, scene: dict,
                     perturbation_pct: float) -> np.ndarray:
    """``trials`` trials of one Tsai-Huang table cell (Tsai & Huang 1984, Sec. V): (X', Y')
    perturbed by ``X' (1 + p/100 u)``, u uniform in [-1, 1].

    -> (trials, len(TSAI_HUANG_ALGS), 4) of (E, R, T-ratio, eps cond H) errors; NaN where an
    estimate failed.
    """
    rng = np.random.default_rng(seed_seq)
    eps = perturbation_pct / 100.0
    out = np.full((trials, len(TSAI_HUANG_ALGS), 4), np.nan)
    for t in range(trials):
        with np.errstate(all="ignore"):
            out[t] = _perturbed_trial(make_scene(rng=rng, image_size=np.inf, rounding=False, **scene), rng, eps)
    return out


def _perturbed_trial(s, rng: np.random.Generator, eps: float) -> np.ndarray:
    """(len(TSAI_HUANG_ALGS), 4) errors of one perturbed trial on scene s."""
    out = np.full((len(TSAI_HUANG_ALGS), 4), np.nan)
    x2 = s.x2_n * (1.0 + eps * rng.uniform(-1.0, 1.0, size=s.x2_n.shape))
    A = design_matrix(homogeneous(s.x1_n), homogeneous(x2))
    cond = eps * np.linalg.cond(A[:, :8])
    E0, r0 = _e9(s.E), translation_ratios(s.T)
    for j, a in enumerate(TSAI_HUANG_ALGS):
        try:
            r = ALGORITHMS[a](s.x1_n, x2)
        except _FAILURES:
            continue
        if r.T is None:
            continue
        # Tsai-Huang: the ratios of Theorem I, (phi1.phi2/phi2.phi3, phi1.phi2/phi1.phi3), from
        # their E (estimate_motion_tsai_huang's T-hat comes from the squares (22)-(24), which
        # lose a small dz: sqrt of a difference clipped at 0).  Weng: from its T-hat.
        T = translation_from_ratios(r.E) if a == "tsai-huang" else r.T
        out[j] = (np.linalg.norm(_e9(r.E) - E0) / np.linalg.norm(E0), rel_err_R(r.R, s.R),
                  np.linalg.norm(translation_ratios(T) - r0) / np.linalg.norm(r0), cond)
    return out


def crb_trials(seed_seq: np.random.SeedSequence, trials: int, scene: dict, gaussian_noise: bool = True) -> np.ndarray:
    """``trials`` scenes, each with its Cramer-Rao bound and the errors of the linear estimate
    (Weng et al. Sec. II, ``estimate_motion``) and of its Sampson refinement (``refine_motion``).

    gaussian_noise: observe the exact projections plus iid N(0, sigma^2) noise, sigma = p / sqrt 12
      (the likelihood the bound is for); False: the scene's observations (rounded to pixels).
    -> (trials, len(CRB_SQUARES)): squared bounds and squared relative errors of R
    (``||dR|| / sqrt 3``) and T-hat; NaN where an estimate failed.
    """
    rng = np.random.default_rng(seed_seq)
    out = np.full((trials, len(CRB_SQUARES)), np.nan)
    with np.errstate(all="ignore"):
        for t in range(trials):
            s = make_scene(rng=rng, **scene)
            if gaussian_noise:
                x1 = s.x1_n + s.sigma * rng.standard_normal(s.x1_n.shape)
                x2 = s.x2_n + s.sigma * rng.standard_normal(s.x2_n.shape)
            else:
                x1, x2 = s.x1_obs, s.x2_obs
            try:
                b = motion_bound(s.points1, s.R, s.T, s.sigma)
                out[t, :2] = b.R_rel ** 2, b.T_rel ** 2
            except _FAILURES:
                pass
            try:
                lin = estimate_motion(x1, x2)
            except _FAILURES:
                continue
            out[t, 2:4] = rel_err_R(lin.R, s.R) ** 2, rel_err_T(lin.T, s.T) ** 2
            try:
                ref = refine_motion(x1, x2, lin)
            except _FAILURES:
                continue
            out[t, 4:] = rel_err_R(ref.R, s.R) ** 2, rel_err_T(ref.T, s.T) ** 2
    return out


def nanmean(a: np.ndarray, axis: int = 0) -> np.ndarray:
    """Mean over trials ignoring failed (NaN) ones; NaN if all failed, without a warning."""
    a = np.asarray(a, dtype=float)
    n = np.sum(~np.isnan(a), axis=axis)
    s = np.nansum(a, axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, s / np.maximum(n, 1), np.nan)


def count_failures(unit_results: list) -> int:
    """Number of trials of the first variant whose estimate failed, over all units."""
    return int(sum(np.isnan(u["errors"][:, 0, 0]).sum() for u in unit_results))

"""The rule of the cross-check, and its record: twoview's (R, T-hat) against the independent
estimate, a chi-square test on their difference with both estimates' covariances.

The difference d lives in the tangent space at twoview's estimate: d_R (3,) = log(R^T R_c), the
right rotation perturbation that takes R to R_c (the convention of MotionCovariance.cov_omega),
and d_T (2,) = the sphere's log map of T_c at T in the basis B (3, 2) of T's tangent plane.
Independent noise, so ``cov(d) = C + C_c`` with C the 5 x 5 covariance of (omega, B^T dT-hat)
of each estimate; the statistic is ``d^T (C + C_c)^-1 d``, chi-square with 5 dof (3 when R alone
is compared).  A difference in R alone above ``sqrt(limit * trace(C_RR + C_c,RR))`` always fails
the joint test (the marginal statistic is at most the joint one and at least
``|d_R|^2 / trace``): those per-angle limits are reported for reading.
"""

from dataclasses import asdict, dataclass

import numpy as np

from ..metrics import rotation_angle, translation_error_deg
from ..motion import MotionResult
from ..motion.covariance import MotionCovariance
from ..motion.linalg import rotation_log
from ..motion.refine import tangent_basis

#: Chi-square quantiles at 1 - FALSE_ALARM for 3 and 5 dof (scipy.stats.chi2.ppf; checked in
#: tests/test_crosscheck.py).
FALSE_ALARM = 1e-4
CHI2_LIMIT = {3: 21.107513, 5: 25.744832}
#: Floor of each std (degrees), added in quadrature: a covariance that claims more than this
#: (a noise-free synthetic pair) does not turn rounding into disagreement.
FLOOR_DEG = 1e-3
#: Without twoview's error estimate, a difference above this many degrees disagrees.
NO_ESTIMATE_LIMIT_DEG = 1.0


@dataclass(frozen=True)
class CrossCheck:
    """An independent estimate against twoview's, and the verdict.

    tool: what estimated it ("pycolmap"); check_rotation_vector_rad (3,) /
    check_translation_direction (3,): its cam2_from_cam1 (None without a pose); correspondences: which (Matches.describe());
    matches / inliers: how many matches it was given and COLMAP's inliers among them;
    sigma_px: the check's own noise std from its inliers' residuals (None without a pose);
    correlation_inflation: their spatial correlation's variance factor, in its covariance;
    rotation_diff_deg / translation_diff_deg: the differences (None without a pose, or T when
    not compared); check_rotation_std_deg / check_translation_std_deg: the check's own
    estimated std (before inflation, the factor its std is multiplied by in the test);
    rotation_limit_deg / translation_limit_deg: a difference above one always
    disagrees (see the module); chi2, chi2_limit, dof: the joint test (None without
    covariances); limit_basis: the rule in words; verdict: "agrees", "disagrees", "no_pose"
    (COLMAP found none on the matches) or "not_finite" (a NaN or infinite difference or
    covariance: nothing vouches for the estimate); disagrees: any verdict but "agrees";
    geometry: what the check's pose comes from ("essential": COLMAP's relative pose;
    "plane_homography" / "rotation_homography": its homography, crosscheck/homography_pose.py).
    """

    tool: str
    check_rotation_vector_rad: tuple[float, ...] | None
    check_translation_direction: tuple[float, ...] | None
    correspondences: str
    matches: int
    inliers: int
    sigma_px: float | None
    inflation: float
    rotation_diff_deg: float | None
    translation_diff_deg: float | None
    check_rotation_std_deg: float | None
    check_translation_std_deg: float | None
    rotation_limit_deg: float | None
    translation_limit_deg: float | None
    chi2: float | None
    chi2_limit: float | None
    dof: int
    limit_basis: str
    verdict: str
    disagrees: bool
    correlation_inflation: float | None = None
    geometry: str = "essential"

    def warning(self) -> str:
        """The one line that says what disagreed, in the terms of what was compared."""
        if self.verdict == "no_pose":
            what = "relative pose" if self.geometry == "essential" else self.geometry.replace("_", " ")
            return (f"the cross-check found no {what} on {self.correspondences}: nothing "
                    "independent confirms this motion")
        t = "n/a" if self.translation_diff_deg is None else f"{self.translation_diff_deg:.3f} deg"
        what = ("its difference or covariance is not finite" if self.verdict == "not_finite"
                else f"it differs by more than {self.limit_basis}")
        via = "" if self.geometry == "essential" else f", {self.geometry.replace('_', ' ')}"
        return (f"the independent cross-check ({self.tool} on {self.correspondences}{via}) disagrees: "
                f"{what}: rotation {self.rotation_diff_deg:.3f} deg, translation {t}")

    def to_dict(self) -> dict:
        """JSON types; a non-finite number (a NaN difference) becomes None."""
        def clean(v):
            if isinstance(v, tuple):
                return [clean(x) for x in v]
            return None if isinstance(v, float) and not np.isfinite(v) else v
        return {k: clean(v) for k, v in asdict(self).items()}


def _block(cov: MotionCovariance, B: np.ndarray, with_t: bool) -> np.ndarray:
    """The covariance of (omega (3,), B^T dT-hat (2,)) (5, 5), or of omega alone (3, 3)."""
    if not with_t:
        return cov.cov_omega
    ot = cov.cov_omega_T @ B
    return np.block([[cov.cov_omega, ot], [ot.T, B.T @ cov.cov_T @ B]])


def difference(R: np.ndarray, T: np.ndarray | None, Rc: np.ndarray, Tc: np.ndarray | None,
               with_t: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """d (5,) or (3,) of the module docstring, and B (3, 2) (None without T)."""
    dR = rotation_log(R.T @ Rc)
    if not with_t:
        return dR, None
    B = tangent_basis(T)
    v = Tc - (Tc @ T) * T
    n = np.linalg.norm(v)
    u = B[:, 0] if n == 0 else v / n
    theta = np.arctan2(n, Tc @ T)
    return np.concatenate([dR, theta * (B.T @ u)]), B


def compare(motion: MotionResult, errors: MotionCovariance | None, Rc: np.ndarray | None,
            Tc: np.ndarray | None, check_cov: MotionCovariance | None, compare_translation: bool,
            inflation: float = 1.0, floor_deg: float = FLOOR_DEG, **record) -> CrossCheck:
    """The verdict on twoview's ``motion`` (its image-noise covariance ``errors``, None without
    an error estimate) against the check's (Rc (3, 3), Tc (3,) unit; None: no pose) with its
    covariance ``check_cov``.  compare_translation: False where the check's T-hat means nothing
    (a pure rotation) or ours vanishes: R alone, 3 dof.  record: the CrossCheck
    fields that describe the check (tool, correspondences, matches, inliers, sigma_px).
    inflation: the check's std is multiplied by it in the test (its covariance by its square);
    floor_deg: added in quadrature to every std (FLOOR_DEG)."""
    with_t = bool(compare_translation and motion.T is not None and Tc is not None)
    dof = 5 if with_t else 3
    record = dict(record, inflation=float(inflation))
    pose = dict(check_rotation_vector_rad=None if Rc is None else tuple(map(float, rotation_log(Rc))),
                check_translation_direction=None if Tc is None else tuple(map(float, Tc)))
    if Rc is None:
        return CrossCheck(**record, **pose, rotation_diff_deg=None, translation_diff_deg=None,
                          check_rotation_std_deg=None, check_translation_std_deg=None,
                          rotation_limit_deg=None, translation_limit_deg=None, chi2=None,
                          chi2_limit=None, dof=dof, limit_basis="no pose", verdict="no_pose",
                          disagrees=True)
    dr = float(np.degrees(rotation_angle(motion.R.T @ Rc)))
    dt = translation_error_deg(motion.T, Tc) if with_t else None
    cr = None if check_cov is None else check_cov.rotation_std_deg
    ct = None if check_cov is None or not with_t else check_cov.translation_direction_std_deg
    common = dict(record, **pose, rotation_diff_deg=dr, translation_diff_deg=dt, check_rotation_std_deg=cr,
                  check_translation_std_deg=ct, dof=dof)
    if errors is None or check_cov is None:
        lim = NO_ESTIMATE_LIMIT_DEG
        finite = np.isfinite(dr) and (dt is None or np.isfinite(dt))
        bad = not finite or dr > lim or (dt is not None and dt > lim)
        return CrossCheck(**common, rotation_limit_deg=lim, translation_limit_deg=lim if with_t else None,
                          chi2=None, chi2_limit=None,
                          limit_basis=f"{lim:g} degree, the limit without an error estimate",
                          verdict=("disagrees" if finite else "not_finite") if bad else "agrees",
                          disagrees=bool(bad))
    d, B = difference(motion.R, motion.T, Rc, Tc, with_t)
    S = (_block(errors, B, with_t) + inflation ** 2 * _block(check_cov, B, with_t)
         + np.radians(floor_deg) ** 2 * np.eye(dof))
    limit = CHI2_LIMIT[dof]
    finite = bool(np.all(np.isfinite(S)) and np.all(np.isfinite(d)))
    try:
        chi2 = float(d @ np.linalg.solve(S, d)) if finite else float("nan")
    except np.linalg.LinAlgError:       # singular: only with floor_deg = 0
        chi2 = float("nan")
    finite = finite and np.isfinite(chi2)
    tr = np.fmax(np.trace(S[:3, :3]), 0.0), np.fmax(np.trace(S[3:, 3:]), 0.0)
    lim_r = float(np.degrees(np.sqrt(limit * tr[0]))) if finite else None
    lim_t = float(np.degrees(np.sqrt(limit * tr[1]))) if finite and with_t else None
    bad = not finite or chi2 > limit
    return CrossCheck(**common, rotation_limit_deg=lim_r, translation_limit_deg=lim_t,
                      chi2=chi2 if finite else None, chi2_limit=limit,
                      limit_basis=(f"the chi-square limit {limit:.1f} ({dof} dof, false alarm "
                                   f"{FALSE_ALARM:g}) of twoview's covariance plus the check's "
                                   f"times {inflation:g}^2"),
                      verdict=("disagrees" if finite else "not_finite") if bad else "agrees",
                      disagrees=bool(bad))

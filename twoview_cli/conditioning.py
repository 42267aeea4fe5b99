"""Weak evidence: when an estimate exists but should not be called "well conditioned".

Three signals, measured on real pairs (bench/bench_overlap.py, bench/README.md):

* the paper's linear estimate (Weng et al. 1989, Section II) and its Sampson refinement are
  two estimates of one motion from the same points, each with its estimated error (Section III
  covariance; the refined covariance).  Their difference, in rotation angle and in the angle
  between the translation directions, over ``hypot(sigma_linear, sigma_refined)``, is a
  z-score that is ~1 when both error models hold and large when the points do not determine
  the motion (a plane, flow that follows a wrong surface): ``linear_disagreement``;
* points behind a camera (the ``negative_depths`` flag of the motion);
* the essential inliers' share of the samples (overlap.OverlapEvidence.inlier_fraction):
  little of the image on one motion;
* the focal length the pair fits best against the calibration's (focal_check.py): a wrong
  calibration gives a confident wrong motion that nothing else flags.
"""

from dataclasses import asdict, dataclass

import numpy as np

from .focal_check import FocalEvidence
from .metrics import rotation_error_deg, translation_error_deg


#: The focal test's z (focal_check) above which the calibration is contradicted.
FOCAL_Z = 10.0


@dataclass(frozen=True)
class ConditioningOptions:
    """max_disagreement_z: the linear/refined difference over its sigma (R or T) above which
    the estimate is degenerate; min_inlier_fraction: essential inliers over the samples below
    which it is (bench/README.md: the conditioning table); max_focal_z: the focal test's z
    above which it is (FOCAL_Z)."""

    max_disagreement_z: float = 8.0
    min_inlier_fraction: float = 0.065
    max_focal_z: float = FOCAL_Z


def linear_disagreement(est) -> tuple[float, float]:
    """(z_R, z_T): the linear vs refined difference of an estimation.Estimate, rotation angle
    and translation-direction angle, each over hypot of the two std (NaN where either estimate
    or its error is missing)."""
    lin, ref, cl, cr = est.linear, est.motion, est.linear_errors, est.errors
    if lin is None or cl is None or cr is None:
        return float("nan"), float("nan")
    zr = rotation_error_deg(lin.R, ref.R) / np.hypot(cl.rotation_std_deg, cr.rotation_std_deg)
    if lin.T is None or ref.T is None:
        return float(zr), float("nan")
    zt = translation_error_deg(lin.T, ref.T) / np.hypot(cl.translation_direction_std_deg,
                                                        cr.translation_direction_std_deg)
    return float(zr), float(zt)


@dataclass(frozen=True)
class Conditioning:
    """The evidence and its reasons: z_R, z_T (linear_disagreement), negative_depths,
    inlier_fraction, focal (focal_check.FocalEvidence, None off the refined general path);
    reasons: one short phrase per signal beyond its threshold (empty: not weak)."""

    z_R: float
    z_T: float
    negative_depths: bool
    inlier_fraction: float
    reasons: tuple[str, ...]
    focal: FocalEvidence | None = None

    @property
    def weak(self) -> bool:
        return bool(self.reasons)

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("z_R", "z_T"):
            d[k] = None if not np.isfinite(d[k]) else float(d[k])
        d["reasons"] = list(self.reasons)
        d["weak"] = self.weak
        return d


def assess(est, inlier_fraction: float,
           options: ConditioningOptions = ConditioningOptions()) -> Conditioning:
    """The conditioning of a general-path estimation.Estimate (module docstring).  -> Conditioning."""
    zr, zt = linear_disagreement(est)
    neg = "negative_depths" in est.motion.flags
    reasons = []
    z = np.nanmax([zr, zt, -np.inf])
    if z > options.max_disagreement_z:
        reasons.append(f"the linear (Sec. II) and refined estimates differ by {z:.1f} times their "
                       "estimated error")
    if neg:
        reasons.append("points lie behind a camera")
    if inlier_fraction < options.min_inlier_fraction:
        reasons.append(f"only {inlier_fraction:.0%} of the samples fit one motion")
    f = est.focal
    if f is not None and f.z > options.max_focal_z:
        reasons.append(f"the pair fits a focal length {f.scale:.3g} times the calibration's "
                       f"({f.scale * f.focal_px:.0f} px against {f.focal_px:.0f} px, {f.z:.0f} "
                       "sigma): check the calibration")
    return Conditioning(z_R=zr, z_T=zt, negative_depths=neg, inlier_fraction=float(inlier_fraction),
                        reasons=tuple(reasons), focal=f)


def general_weakness(general, options: ConditioningOptions = ConditioningOptions()) -> str:
    """Why the general model (an estimation.Estimate) is not supported ("" when it is): its
    linear and refined estimates disagree beyond max_disagreement_z times their sigma, points
    lie behind a camera, or its motion is undetermined."""
    z = np.nanmax([*linear_disagreement(general), -np.inf])
    out = []
    if z > options.max_disagreement_z:
        out.append(f"the general model's linear and refined estimates differ by {z:.1f} sigma")
    if "negative_depths" in general.motion.flags:
        out.append("the general model puts points behind a camera")
    if undetermined(general):
        out.append("the general model's motion is not determined (degenerate covariance)")
    return "; ".join(out)


def undetermined(general) -> bool:
    """The general model's motion is not determined: a degenerate covariance, or A^T A rank
    deficient (what a plane or a pure rotation does to E, Sec. II)."""
    return bool(any(c is not None and c.degenerate for c in (general.errors, general.linear_errors))
                or "rank_deficient" in general.motion.flags)

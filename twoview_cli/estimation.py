"""The estimation stage of a pair: the scene's configuration decides the path.

general: the paper's algorithm (or a baseline), the Sampson refinement, their covariances.
planar / pure_rotation: the homography solvers (motion/planar.py, motion/pure_rotation.py)
give the reported motion; the paper's linear estimate stays in the report, marked as not
determined by this configuration.  degenerate: the general path, flagged (exit 3).
near_planar: the homography's path, flagged, when the H/E ratio is near the threshold and
the general model's own evidence does not support it (``estimate``).
"""

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .blocks import sampson_check, transfer_check, widened, widening_warning
from .calibration.uncertainty import IntrinsicsStd, calibration_inputs
from .calibration import Calibration, mean_focal_px
from .errors import EstimationError, InputError
from .focal_check import FocalEvidence, focal_evidence
from .conditioning import general_weakness, undetermined
from .configuration import ConfigurationEvidence, ConfigurationOptions, classify
from .motion import ESTIMATORS, LinearSolution, MotionResult
from .motion.covariance import MotionCovariance, motion_covariance
from .motion.from_homography import (motion_from_planar, motion_from_rotation, planar_errors,
                                     rotation_errors)
from .motion.planar import (planar_calibration_covariance, planar_covariance, planar_linearization,
                           planar_motion, transfer_sigma)
from .motion.pure_rotation import (rotation_calibration_covariance, rotation_covariance,
                                   rotation_linearization, rotation_motion)
from .motion.refine import refine_motion
from .motion.refined_covariance import (Linearization, calibration_covariance, linearize,
                                        refined_covariance)
from .motion.robust import refine_motion_robust, robust_weights
from .noise import (NoiseModel, noise_model, residual_sigma, sample_inflation, sampson_inflation,
                    structure_noise, transfer_inflation, transfer_structure_noise)
from .run_options import RunOptions
from .trim import sampson_outliers

#: The refinement's losses (RunOptions.loss): squared Sampson distances, or Cauchy (robust.py).
LOSSES = ("squared", "cauchy")
#: Parameters of the homography fits, for the degrees of freedom of their sigma.
PLANAR_PARAMS, ROTATION_PARAMS = 8, 3


@dataclass(frozen=True)
class ConsistentSamples:
    """The flow-consistent samples: idx (K,) their indices among all samples, x1_px, x2_px
    (K, 2) in pixels, x1_n, x2_n (K, 2) undistorted, essential (K,) bool MAGSAC's
    essential-matrix inliers; cov1_px, cov2_px (K, 2, 2): their unit-sigma noise shapes."""

    idx: np.ndarray
    x1_px: np.ndarray
    x2_px: np.ndarray
    x1_n: np.ndarray
    x2_n: np.ndarray
    essential: np.ndarray
    cov1_px: np.ndarray
    cov2_px: np.ndarray


@dataclass(frozen=True)
class Estimate:
    """What the estimation stage gives the pair's result (see PairResult)."""

    motion: MotionResult
    errors: MotionCovariance | None
    noise_errors: MotionCovariance | None
    calibration_errors: MotionCovariance | None
    noise: NoiseModel
    used: np.ndarray
    rotation_method: str
    linear: MotionResult | None
    linear_errors: MotionCovariance | None
    linear_solution: LinearSolution | None
    linear_determined: bool
    internals: Any
    configuration: ConfigurationEvidence | None
    warnings: tuple[str, ...] = ()
    trimmed: np.ndarray | None = None      # (K,) bool over kept: dropped by trim.py, refitted
    focal: FocalEvidence | None = None     # the refined general path's focal test (focal_check)


def decide_configuration(kept: ConsistentSamples, threshold_n: float, focal_px: float,
                         options: RunOptions) -> ConfigurationEvidence | None:
    """The verdict from the evidence (configuration.classify), or None with
    ``--configuration general`` (the paper's algorithm whatever the scene)."""
    if options.configuration == "general":
        return None
    copts = ConfigurationOptions(max_h_inlier_ratio=options.max_h_inlier_ratio,
                                 min_parallax_px=options.min_parallax_px)
    return classify(kept.x1_n, kept.x2_n, kept.essential, threshold_n, focal_px, options.seed,
                    copts)


def _linear(x1, x2, options: RunOptions, alpha: float):
    estimator = ESTIMATORS[options.algorithm]
    motion, internals = estimator.solve(x1, x2, alpha, options.rotation_method)
    return estimator, motion, internals


def _calibration_inputs(kept: ConsistentSamples, mask: np.ndarray, cal1: Calibration,
                        cal2: Calibration, intrinsics: IntrinsicsStd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """calibration_inputs (dx1_dk, dx2_dk, cov_k) at the inliers ``mask`` (K,) bool."""
    return calibration_inputs(cal1, cal2, intrinsics.std1,
                              None if intrinsics.shared else intrinsics.std2,
                              kept.x1_px[mask], kept.x2_px[mask], kept.x1_n[mask], kept.x2_n[mask])


def calibration_share(kept: ConsistentSamples, motion: MotionResult, cal1: Calibration,
                      cal2: Calibration, intrinsics: IntrinsicsStd, lin: Linearization) -> MotionCovariance:
    """The intrinsics' uncertainty in the refined motion (motion.refine.calibration_covariance
    at the refinement's linearization ``lin``, weights included, over the essential inliers)."""
    e = kept.essential
    d1, d2, cov_k = _calibration_inputs(kept, e, cal1, cal2, intrinsics)
    return calibration_covariance(kept.x1_n[e], kept.x2_n[e], motion, d1, d2, cov_k,
                                  linearization=lin)


def estimate_general(kept: ConsistentSamples, n_samples: int, cal1: Calibration, cal2: Calibration,
                     options: RunOptions, alpha: float, evidence: ConfigurationEvidence | None,
                     intrinsics: IntrinsicsStd, trim: bool = True) -> Estimate:
    """The paper's path on the essential-matrix inliers: Section II (or a baseline), the
    Sampson refinement (squared or, ``loss="cauchy"``, robust: its weights enter the
    covariances), Section III and the refined covariance; with known intrinsics' std,
    their share is added to the refined covariance.  With ``trim``, inliers whose Sampson
    residual under the (refined) motion is far beyond the others' (trim.py) are dropped and
    the whole path redone without them."""
    if options.loss not in LOSSES:
        raise InputError(f"loss must be one of {list(LOSSES)}, got {options.loss!r:.40}")
    x1, x2 = kept.x1_n[kept.essential], kept.x2_n[kept.essential]
    used = np.zeros(n_samples, bool)
    used[kept.idx[kept.essential]] = True
    estimator, motion, internals = _linear(x1, x2, options, alpha)
    linear = weights = None
    if options.refine and estimator.refinable and motion.T is not None:
        if options.loss == "cauchy":
            linear, motion = motion, refine_motion_robust(x1, x2, motion, alpha=alpha)
            weights = robust_weights(x1, x2, motion)
        else:
            linear, motion = motion, refine_motion(x1, x2, motion, alpha=alpha)
    drop = sampson_outliers(kept, motion, cal1, cal2) if trim and motion.T is not None else None
    if drop is not None and drop.any():
        return replace(estimate_general(replace(kept, essential=kept.essential & ~drop), n_samples,
                                        cal1, cal2, options, alpha, evidence, intrinsics, False),
                       trimmed=drop)
    inflation = (sampson_inflation(motion, x1, x2, used, options.grid, kept.x1_px[kept.essential],
                                   (cal1.width, cal1.height)) if options.correlated_noise else 1.0)
    if options.noise == "structure":
        e = kept.essential
        noise = structure_noise(motion, x1, x2, kept.cov1_px[e], kept.cov2_px[e], cal1, cal2,
                                options.sigma, inflation)
    else:
        noise = noise_model(options.sigma, lambda: residual_sigma(motion, cal1, cal2), inflation,
                            cal1, cal2)
    errors = linear_errors = calib = check = None
    solution = internals if isinstance(internals, LinearSolution) else None
    if solution is not None:                # Section III exists for Weng et al.'s solution only
        linear_errors = motion_covariance(x1, x2, solution, cov1=noise.cov1_n, cov2=noise.cov2_n)
        errors = linear_errors
        if linear is not None:              # the refined optimum's: noise, then calibration
            lin = linearize(x1, x2, motion, weights)
            errors = refined_covariance(x1, x2, motion, cov1=noise.cov1_n, cov2=noise.cov2_n,
                                        linearization=lin)
            check = sampson_check(lin, noise.cov1_n, noise.cov2_n, kept.x1_px[kept.essential])
            errors, linear_errors = widened(errors, check), widened(linear_errors, check)
            if intrinsics.known:
                calib = calibration_share(kept, motion, cal1, cal2, intrinsics, lin)
    noise_errors = errors
    if calib is not None:
        errors = errors.plus(calib)
    focal = None if linear is None else _focal(kept, used, motion, cal1, cal2, options, intrinsics)
    return Estimate(motion=motion, errors=errors, noise_errors=noise_errors,
                    calibration_errors=calib, noise=replace(noise, check=check), used=used,
                    rotation_method=estimator.rotation or options.rotation_method, linear=linear,
                    linear_errors=linear_errors if linear is not None else None,
                    linear_solution=solution, linear_determined=True, internals=internals,
                    configuration=evidence, warnings=widening_warning(check), focal=focal)


def homography_noise(kept: ConsistentSamples, m: np.ndarray, H: np.ndarray, residuals: np.ndarray,
                     used: np.ndarray, cal1: Calibration, cal2: Calibration, options: RunOptions,
                     n_params: int, focal_px: float) -> NoiseModel:
    """The noise model of a homography fit on the inliers ``m`` (K,) bool, as the general
    path builds it: the correlation inflation of the transfer residuals (N, 4) over the grid
    (noise.transfer_inflation), then per-point structure-tensor shapes with sigma fitted to
    the residuals' predicted variances (noise.transfer_structure_noise), or isotropic noise
    with sigma from the symmetric transfer residuals (planar.transfer_sigma)."""
    inflation = (transfer_inflation(residuals, used, options.grid, kept.x1_px[m],
                                    (cal1.width, cal1.height)) if options.correlated_noise else 1.0)
    if options.noise == "structure":
        return transfer_structure_noise(kept.x1_n[m], kept.x2_n[m], H, kept.cov1_px[m],
                                        kept.cov2_px[m], cal1, cal2, options.sigma, inflation,
                                        n_params)
    return noise_model(options.sigma, lambda: (transfer_sigma(residuals, n_params) * focal_px,
                       "auto: symmetric transfer residuals of the homography"), inflation,
                       cal1, cal2)


def _focal(kept: ConsistentSamples, used, motion, cal1, cal2, options: RunOptions,
           intrinsics: IntrinsicsStd) -> FocalEvidence | None:
    """focal_check on the used samples of the refined motion, with their correlation inflation
    (noise.sample_inflation, as the noise model's)."""
    e = kept.essential
    def inflation(r):
        return (sample_inflation(r, used, options.grid, kept.x1_px[e], (cal1.width, cal1.height))
                if options.correlated_noise else 1.0)
    return focal_evidence(kept.x1_n[e], kept.x2_n[e], motion.R, motion.T, mean_focal_px(cal1, cal2),
                          inflation, intrinsics.focal_rel_std(cal1, cal2))


def estimate_homography(kept: ConsistentSamples, n_samples: int, cal1: Calibration,
                        cal2: Calibration, options: RunOptions, alpha: float, focal_px: float,
                        evidence: ConfigurationEvidence,
                        intrinsics: IntrinsicsStd = IntrinsicsStd(None, None, True)) -> Estimate:
    """A planar scene or a pure rotation: the homography's inliers, its solver and covariance
    under the general path's noise model (homography_noise: per-point shapes, correlation
    inflation), plus the intrinsics' share when their std is known (the implicit function
    theorem at the transfer-error optimum).  The paper's linear estimate on E's inliers is
    kept as ``linear``, not determined by this configuration.  Nothing is trimmed here
    (trim.py: measured worse on the planar path)."""
    m = evidence.homography_inliers
    x1, x2 = kept.x1_n[m], kept.x2_n[m]
    used = np.zeros(n_samples, bool)
    used[kept.idx[m]] = True
    if evidence.configuration == "planar":
        pm = planar_motion(x1, x2, evidence.H)
        motion, params, H = motion_from_planar(x1, x2, pm), PLANAR_PARAMS, pm.H
        cov_of, calib_of, errors_of = planar_covariance, planar_calibration_covariance, planar_errors
        lin_of = planar_linearization
    else:
        pm = rotation_motion(x1, x2, evidence.H)
        motion, params, H = motion_from_rotation(pm), ROTATION_PARAMS, pm.R
        cov_of, calib_of = rotation_covariance, rotation_calibration_covariance
        errors_of, lin_of = rotation_errors, rotation_linearization
    noise = homography_noise(kept, m, H, pm.residuals, used, cal1, cal2, options, params, focal_px)
    noise_errors = errors_of(motion, cov_of(x1, x2, pm, cov1=noise.cov1_n, cov2=noise.cov2_n))
    check = transfer_check(*lin_of(x1, x2, pm), pm.residuals, noise.cov1_n, noise.cov2_n,
                           kept.x1_px[m], translation=motion.T is not None)
    noise_errors = errors = widened(noise_errors, check)
    calib = None
    if intrinsics.known:
        calib = errors_of(motion, calib_of(x1, x2, pm,
                                           *_calibration_inputs(kept, m, cal1, cal2, intrinsics)))
        errors = noise_errors.plus(calib)
    e1, e2 = kept.x1_n[kept.essential], kept.x2_n[kept.essential]
    _, linear, internals = _linear(e1, e2, options, alpha)
    return Estimate(motion=motion, errors=errors, noise_errors=noise_errors,
                    calibration_errors=calib, noise=replace(noise, check=check), used=used,
                    rotation_method="homography",
                    linear=linear, linear_errors=None,
                    linear_solution=internals if isinstance(internals, LinearSolution) else None,
                    linear_determined=False, internals=internals, configuration=evidence,
                    warnings=widening_warning(check) + (
                        (f"--loss {options.loss}: the homography is fitted on the squared "
                         "transfer error; the loss applies to the Sampson refinement only",)
                        if options.loss != "squared" else ()))


def estimate(kept: ConsistentSamples, n_samples: int, cal1: Calibration, cal2: Calibration,
             options: RunOptions, alpha: float, threshold_n: float, focal_px: float,
             intrinsics: IntrinsicsStd) -> Estimate:
    """The configuration's verdict, then its path (module docstring).  Near the threshold
    (h_e_ratio in (near_planar_ratio, max_h_inlier_ratio]) both models are fitted: the general
    one stands unless general_weakness finds it unsupported, or the homography is a rotation
    under another focal (focal_mismatch); then the homography's motion is reported as
    ``near_planar``, or as ``pure_rotation`` when it is a rotation under the calibration's own
    focal and the general motion is undetermined (the evidence is then not ambiguous)."""
    evidence = decide_configuration(kept, threshold_n, focal_px, options)
    homography = lambda ev: estimate_homography(kept, n_samples, cal1, cal2, options, alpha,
                                                focal_px, ev, intrinsics)
    if evidence is not None and evidence.configuration in ("planar", "pure_rotation"):
        try:
            return homography(evidence)
        except EstimationError:     # no decomposition in front of both cameras: not a plane
            evidence = replace(evidence, configuration="general")
    general = estimate_general(kept, n_samples, cal1, cal2, options, alpha, evidence, intrinsics)
    if (evidence is None or evidence.configuration != "general"
            or evidence.homography_configuration is None
            or not evidence.h_e_ratio > evidence.options.near_planar_ratio):
        return general
    reason = general_weakness(general)
    if not reason and evidence.focal_mismatch and evidence.homography_configuration == "pure_rotation":
        reason = (f"the homography is a rotation if f ~ {evidence.focal_for_rotation_px:.0f} px "
                  "(a general motion under a wrong focal length)")
    if not reason:
        return general
    conf = evidence.homography_configuration
    try:
        near = homography(replace(evidence, configuration=conf))
    except EstimationError:
        return general
    if conf == "pure_rotation" and not evidence.focal_mismatch and undetermined(general):
        return near
    return replace(near, configuration=replace(evidence, configuration="near_planar",
                                               near_planar_reason=reason))

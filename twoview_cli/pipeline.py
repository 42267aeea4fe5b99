"""run_pair: the one path from two image files to motion, structure and estimated errors,
shared by ``twoview run`` and ``twoview batch``.  Silent: no printing, progress by callback.

Stages, one function each: load the images, find correspondences, reject outliers (MAGSAC on
the calibrated samples), estimate the motion (and refine it), build the noise model, estimate
the errors, cross-check with COLMAP on SIFT matches (crosscheck/).  Units: ``_px`` pixels of
the input images, ``_n`` calibrated (K^-1, undistorted).
"""

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .calibration import Calibration, mean_focal_px
from .correspondences import Correspondences, essential_inliers
from .crosscheck import CrossCheck, cross_check, matches_from_guidance
from .crosscheck.homography_pose import ESSENTIAL, GEOMETRY_OF, PLANE
from .errors import EstimationError, ImageSizeError
from .conditioning import Conditioning, assess
from .configuration import ConfigurationEvidence
from .estimation import ConsistentSamples, Estimate, IntrinsicsStd, estimate
from .flow_resolution import FlowPair, check_grid, colours_at, overlay_image, pair_correspondences, read_pair
from .motion import LinearSolution, MotionResult
from .motion.covariance import MotionCovariance
from .noise import NoiseModel
from .options_used import OptionsUsed, option_warnings, options_used
from .overlap import OverlapEvidence, check_not_mirrored, check_overlap, overlap_evidence
from .pair_warnings import warnings_for
from .run_options import RunOptions

#: Longest side of the picture of image 1 kept for flow.png.
OVERLAY_SIDE = 1024
#: The cross-check shares the guidance's SIFT matches when they were found at this size or more
#: (and COLMAP keeps enough of them, crosscheck.check.MIN_SHARED_INLIERS); else it extracts its
#: own (crosscheck.matches.DEFAULT_SIDE).  bench/bench_crosscheck.py.
CHECK_SIDE = 640


@dataclass(frozen=True)
class PairResult:
    """Everything one pair produced.

    x1_px, x2_px (N, 2): every sample, pixels of each image; used (N,): the inliers the motion
    was computed from; reason (N,) str: why each other sample was rejected ("" when used):
    "out_of_image", "forward_backward", "silhouette", "robust_outlier" (MAGSAC's, or trim.py's) or
    "off_homography".  counts: {"sampled", "rejected": {reason: count}, "used", "trimmed"}.
    motion: the reported estimate (the Sampson refinement by default); errors: its covariance,
    None without an error estimate; noise_errors / calibration_errors: its shares from the
    image noise and from the intrinsics' uncertainty (None when unknown).  linear / linear_errors: the Section II solution and its
    Section III covariance when ``motion`` is its refinement (else None); linear_solution: the
    Section II internals when the algorithm is Weng et al.'s; internals: the estimator's own
    (LTSolution for L-T).  rotation_method: how R was obtained, as reported.
    overlap: the evidence that the images overlap (overlap.py); conditioning: the general
    path's weak-evidence signals (conditioning.py; None on the homography paths unless the
    overlap is weak), whose
    reasons set ``degenerate``.  options_used: the options as they took effect (options_used.py).
    colours (M, 3) uint8 RGB of image 1 at the M used samples; overlay (h, w, 3) uint8 RGB:
    image 1 at most OVERLAY_SIDE px, ``overlay_scale`` its size over the image's.
    """

    image1: str
    image2: str
    calib1: Calibration
    calib2: Calibration
    options: RunOptions
    x1_px: np.ndarray
    x2_px: np.ndarray
    used: np.ndarray
    reason: np.ndarray
    counts: dict[str, Any]
    motion: MotionResult
    errors: MotionCovariance | None
    noise_errors: MotionCovariance | None
    calibration_errors: MotionCovariance | None
    noise: NoiseModel
    degenerate: bool
    rotation_method: str
    configuration: ConfigurationEvidence | None
    overlap: OverlapEvidence
    conditioning: Conditioning | None
    options_used: OptionsUsed
    linear_determined: bool
    linear: MotionResult | None
    linear_errors: MotionCovariance | None
    linear_solution: LinearSolution | None
    internals: Any
    crosscheck: CrossCheck | None
    colours: np.ndarray
    overlay: np.ndarray
    overlay_scale: float
    timing_s: dict[str, float]
    warnings: tuple[str, ...]


class _Stages:
    """Times each stage into ``timing_s`` and tells ``progress`` when it starts."""

    def __init__(self, progress: Callable[[str], None] | None):
        self.say = progress or (lambda stage: None)
        self.timing_s: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        self.say(name)
        t0 = time.perf_counter()
        yield
        self.timing_s[name] = time.perf_counter() - t0


def load_pair(image1: str | Path, image2: str | Path, calib1: Calibration,
              calib2: Calibration | None, max_pixels: int, max_side: int | None = None
              ) -> tuple[FlowPair, Calibration, Calibration]:
    """Read both images at the flow resolution of ``max_side`` (flow_resolution.read_pair; full
    size without it) and fit each calibration to its full image size.

    -> (FlowPair, cal1, cal2).  Raises ImageSizeError for two sizes and one calibration,
    InputError for sizes that do not fit, EstimationError for identical images (identical at
    the flow resolution).
    """
    pair = read_pair(image1, image2, max_side, max_pixels, OVERLAY_SIDE)
    (w1, h1), (w2, h2) = pair.size1, pair.size2
    if calib2 is None and pair.size1 != pair.size2:
        raise ImageSizeError(f"{image1} is {w1}x{h1} but {image2} is {w2}x{h2}")
    cal1 = calib1.scaled_to(w1, h1)
    cal2 = (calib2 or calib1).scaled_to(w2, h2)
    if pair.grey1.shape == pair.grey2.shape and np.array_equal(pair.grey1, pair.grey2):
        raise EstimationError("the two images are identical: there is no motion to estimate")
    return pair, cal1, cal2


def reject_outliers(corr: Correspondences, cal1: Calibration, cal2: Calibration,
                    options: RunOptions) -> tuple[ConsistentSamples, dict]:
    """Undistort the flow-consistent samples and find MAGSAC's essential-matrix inliers.

    -> (ConsistentSamples, counts).  Raises EstimationError when fewer than 8 survive.
    """
    idx = np.flatnonzero(corr.keep)
    x1_n = cal1.undistort(corr.x1_px[idx])
    x2_n = cal2.undistort(corr.x2_px[idx])
    essential = essential_inliers(x1_n, x2_n, options.ransac_threshold_px / mean_focal_px(cal1, cal2),
                            options.seed)
    counts = {"sampled": int(len(corr.x1_px)),
              "rejected": {**corr.rejected, "robust_outlier": int(len(idx) - essential.sum())},
              "used": int(essential.sum())}
    if corr.guidance is not None:
        counts["guidance"] = corr.guidance.summary()
    if corr.source is not None:
        counts["sources"] = {k: {"sampled": int(np.sum(corr.source == k)),
                                 "essential_inliers": int(np.sum(corr.source[idx[essential]] == k))}
                             for k in ("flow", "sift")}
    if counts["used"] < 8:
        raise EstimationError(f"only {counts['used']} usable correspondences (need 8): "
                              f"{counts['rejected']}; the images may not overlap")
    return ConsistentSamples(idx=idx, x1_px=corr.x1_px[idx], x2_px=corr.x2_px[idx], x1_n=x1_n,
                             x2_n=x2_n, essential=essential, cov1_px=corr.cov1_px[idx],
                             cov2_px=corr.cov2_px[idx]), counts


def sample_reasons(corr: Correspondences, kept: ConsistentSamples, used: np.ndarray) -> np.ndarray:
    """(N,) str: why each sample is not used (see PairResult.reason); "" for the used ones.
    A sample outside image 2 has no forward-backward error (corr.fb_error_px is NaN)."""
    reason = np.where(np.isfinite(corr.fb_error_px), "forward_backward", "out_of_image").astype("<U16")
    if corr.reason is not None:
        reason[corr.reason == "silhouette"] = "silhouette"
    reason[kept.idx] = "off_homography"
    reason[kept.idx[~kept.essential]] = "robust_outlier"
    reason[used] = ""
    return reason


def intrinsics_std(cal1: Calibration, cal2: Calibration, shared: bool,
                   options: RunOptions) -> IntrinsicsStd:
    """Each camera's intrinsics std: from its calibration file, else ``--calib-std``."""
    given = None if options.calib_std is None else np.asarray(options.calib_std, float)
    def std(cal):
        return cal.std if cal.std is not None else given
    return IntrinsicsStd(std1=std(cal1), std2=std(cal2), shared=shared)


def is_degenerate(est: Estimate, cond: Conditioning | None) -> bool:
    """Degenerate or weakly supported: a degenerate covariance, A^T A rank deficient (general
    path), a plane's decompositions undecided, the ``degenerate`` / ``near_planar``
    configuration, a focal the rotation's homography contradicts, weak evidence (conditioning)."""
    ev, flags = est.configuration, est.motion.flags
    conf = None if ev is None else ev.configuration
    return bool(any(c is not None and c.degenerate for c in (est.errors, est.linear_errors))
                or "rank_deficient" in flags and est.linear_determined or "planar_undecided" in flags
                or conf in ("degenerate", "near_planar")
                or ev is not None and ev.focal_mismatch and conf == "pure_rotation"
                or cond is not None and cond.weak)


def independent_check(pair: FlowPair, cal1: Calibration, cal2: Calibration,
                      corr: Correspondences, est: Estimate, seed: int) -> CrossCheck:
    """The cross-check (crosscheck/) of ``est`` on SIFT matches: the guidance's when it found
    them at CHECK_SIDE px or more and they are enough (no second SIFT), else its own.  Its
    difference is tested against the image noise's share of our covariance: the calibration's
    share moves both estimates alike.  Its own SIFT runs on the pair at the flow resolution
    (pair.grey1, pair.grey2), its matches in full-size pixels (cal1, cal2 are full size).
    A homography's motion meets the check's own homography (a plane's T-hat compared too)."""
    noise_errors = est.errors if est.noise_errors is None else est.noise_errors
    shared = matches_from_guidance(corr.guidance, min(CHECK_SIDE, max(pair.size1)),
                                   max(pair.size1))
    geometry = GEOMETRY_OF.get(est.motion.algorithm, ESSENTIAL)
    return cross_check(pair.grey1, pair.grey2, cal1, cal2, est.motion, noise_errors,
                       compare_translation=est.linear_determined or geometry == PLANE,
                       matches=shared, seed=seed, geometry=geometry)


def correspond(pair: FlowPair, options: RunOptions, points1_px: np.ndarray | None) -> Correspondences:
    """The correspondence stage with the run's options (flow_resolution.pair_correspondences)."""
    return pair_correspondences(pair, options.fb_threshold_px, grid=options.grid,
                                method=options.flow, preset=options.preset,
                                guidance=options.guidance, sampling=options.sampling,
                                fb_check=options.fb_check, seed=options.seed,
                                points1_px=points1_px, sparse=options.sparse)


def count_used(counts: dict, est: Estimate, kept: ConsistentSamples) -> ConsistentSamples:
    """counts["used"] from the estimate; what it trimmed (trim.py) are robust outliers too
    (-> kept without them); on the homography paths, E's inliers the homography leaves out
    are "off_homography" (none for a degenerate verdict)."""
    counts["trimmed"] = 0 if est.trimmed is None else int(est.trimmed.sum())
    if est.trimmed is not None:
        kept = replace(kept, essential=kept.essential & ~est.trimmed)
        counts["rejected"]["robust_outlier"] += counts["trimmed"]
    counts["used"] = int(est.used.sum())
    conf = None if est.configuration is None else est.configuration.configuration
    if conf is not None and conf != "general":
        counts["rejected"]["off_homography"] = (0 if conf == "degenerate" else
                                                max(0, int(kept.essential.sum()) - counts["used"]))
    return kept


def run_pair(image1: str | Path, image2: str | Path, calib1: Calibration,
             calib2: Calibration | None = None, options: RunOptions = RunOptions(),
             progress: Callable[[str], None] | None = None,
             points1_px: np.ndarray | None = None) -> PairResult:
    """Motion and structure between two images.  -> PairResult.

    image1, image2: paths; calib1: Calibration of image 1 (and of image 2 unless calib2).
    progress: optional callable(stage: str) told when each stage starts.  points1_px (M, 2)
    or None: pixels of image 1 to sample where they fall (find_correspondences; track linking).
    Raises ImageError / InputError for bad input, EstimationError when fewer than 8
    correspondences survive, the images are identical or do not overlap (overlap.py).  A degenerate configuration is not
    an error: ``degenerate`` is set and the caller decides.
    """
    stage = _Stages(progress)
    with stage("load"):
        pair, cal1, cal2 = load_pair(image1, image2, calib1, calib2, options.max_pixels,
                                     options.max_side)
        check_grid(options.grid, *pair.size1)
        px = options.at_flow_scale(pair.scale)           # its thresholds in full-size pixels
    with stage("flow"):
        corr = correspond(pair, px, points1_px)
        check_not_mirrored(None if corr.guidance is None else corr.guidance.mirror)
    with stage("rejection"):
        kept, counts = reject_outliers(corr, cal1, cal2, px)
        overlap = overlap_evidence(len(corr.x1_px), corr.keep, kept.essential, corr.guidance)
        check_overlap(overlap)

    f_mean = mean_focal_px(cal1, cal2)
    with stage("motion"):
        est = estimate(kept, len(corr.x1_px), cal1, cal2, px, px.alpha_px / f_mean,
                       px.ransac_threshold_px / f_mean, f_mean,
                       intrinsics_std(cal1, cal2, calib2 is None, options))
    motion, errors = est.motion, est.errors
    kept = count_used(counts, est, kept)
    cond = assess(est, overlap.inlier_fraction) if est.linear_determined or overlap.weak else None
    degenerate = is_degenerate(est, cond)
    used_options = options_used(px, est, corr.guidance)
    warnings = warnings_for(motion, degenerate, est, cond) + option_warnings(
        options, used_options, corr.guidance)

    cross = None
    if options.crosscheck:
        with stage("crosscheck"):
            cross = independent_check(pair, cal1, cal2, corr, est, options.seed)
            if cross.disagrees:
                warnings.append(cross.warning())

    reason = sample_reasons(corr, kept, est.used)
    overlay, scale = overlay_image(pair, OVERLAY_SIDE)
    return PairResult(
        image1=str(image1), image2=str(image2), calib1=cal1, calib2=cal2, options=options,
        x1_px=corr.x1_px, x2_px=corr.x2_px, used=est.used, reason=reason, counts=counts, motion=motion,
        errors=errors, noise_errors=est.noise_errors, calibration_errors=est.calibration_errors,
        noise=est.noise, degenerate=degenerate,
        rotation_method=est.rotation_method, configuration=est.configuration,
        overlap=overlap, conditioning=cond, options_used=used_options,
        linear=est.linear, linear_errors=est.linear_errors, linear_determined=est.linear_determined,
        linear_solution=est.linear_solution, internals=est.internals, crosscheck=cross,
        colours=colours_at(pair, corr.x1_px[est.used]), overlay=overlay, overlay_scale=scale,
        timing_s=stage.timing_s, warnings=tuple(warnings))

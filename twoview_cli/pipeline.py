"""run_pair: the one path from two image files to motion, structure and estimated errors,
shared by ``twoview run`` and ``twoview batch``.  Silent: no printing, progress by callback.

Stages, one function each: load the images, find correspondences, reject outliers (MAGSAC on
the calibrated samples), estimate the motion (and refine it), build the noise model, estimate
the errors, cross-check with COLMAP.  Units: ``_px`` pixels of the input images, ``_n``
calibrated (K^-1, undistorted).
"""

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .calibration import Calibration, load_image
from .correspondences import Correspondences, essential_inliers, find_correspondences
from .crosscheck import CrossCheck, compare_with_colmap
from .errors import EstimationError, InputError
from .configuration import ConfigurationEvidence
from .estimation import Estimate, Inliers, IntrinsicsStd, estimate
from .motion import LinearSolution, MotionResult
from .motion.covariance import MotionCovariance
from .noise import NoiseModel
from .run_options import RunOptions

#: Longest side of the picture of image 1 kept for flow.png.
OVERLAY_SIDE = 1024


@dataclass(frozen=True)
class PairResult:
    """Everything one pair produced.

    x1_px, x2_px (N, 2): every sample, pixels of each image; used (N,): the inliers the motion
    was computed from; reason (N,) str: why each other sample was rejected ("" when used):
    "out_of_image", "forward_backward", "robust_outlier" or "off_homography".  counts: {"sampled", "rejected": {reason: count}, "used"}.
    motion: the reported estimate (the Sampson refinement by default); errors: its covariance,
    None without an error estimate; noise_errors / calibration_errors: its shares from the
    image noise and from the intrinsics' uncertainty (None when unknown).  linear / linear_errors: the Section II solution and its
    Section III covariance when ``motion`` is its refinement (else None); linear_solution: the
    Section II internals when the algorithm is Weng et al.'s; internals: the estimator's own
    (LTSolution for L-T).  rotation_method: how R was obtained, as reported.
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
              calib2: Calibration | None, max_pixels: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Calibration, Calibration]:
    """Read both images and fit each calibration to its image size.

    -> (grey1 (H1, W1) uint8, grey2 (H2, W2) uint8, rgb1 (H1, W1, 3) uint8, cal1, cal2).
    Raises InputError for sizes that do not fit, EstimationError for identical images.
    """
    g1, rgb1 = load_image(image1, max_pixels)
    g2, _ = load_image(image2, max_pixels)
    if calib2 is None and g1.shape != g2.shape:
        raise InputError(f"{image1} is {g1.shape[1]}x{g1.shape[0]} but {image2} is "
                         f"{g2.shape[1]}x{g2.shape[0]}; give --calib2 for the second camera")
    cal1 = calib1.scaled_to(g1.shape[1], g1.shape[0])
    cal2 = (calib2 or calib1).scaled_to(g2.shape[1], g2.shape[0])
    if g1.shape == g2.shape and np.array_equal(g1, g2):
        raise EstimationError("the two images are identical: there is no motion to estimate")
    return g1, g2, rgb1, cal1, cal2


def check_grid(grid: tuple[int, int], width: int, height: int) -> None:
    """A sample grid must leave at least 4 px per cell: InputError otherwise."""
    if grid[0] * 4 > width or grid[1] * 4 > height:
        raise InputError(f"--grid {grid[0]}x{grid[1]} does not fit a {width}x{height} image "
                         f"(at most {width // 4}x{height // 4}: 4 px per cell)")


def reject_outliers(corr: Correspondences, cal1: Calibration, cal2: Calibration,
                    options: RunOptions) -> tuple[Inliers, dict]:
    """Undistort the flow-consistent samples and find MAGSAC's essential-matrix inliers.

    -> (Inliers, counts).  Raises EstimationError when fewer than 8 survive.
    """
    idx = np.flatnonzero(corr.keep)
    x1_n = cal1.undistort(corr.x1_px[idx])
    x2_n = cal2.undistort(corr.x2_px[idx])
    inl = essential_inliers(x1_n, x2_n, options.ransac_threshold_px / mean_focal(cal1, cal2),
                            options.seed)
    counts = {"sampled": int(len(corr.x1_px)),
              "rejected": {**corr.rejected, "robust_outlier": int(len(idx) - inl.sum())},
              "used": int(inl.sum())}
    if corr.guidance is not None:
        counts["guidance"] = corr.guidance.summary()
    if corr.source is not None:
        counts["sources"] = {k: {"sampled": int(np.sum(corr.source == k)),
                                 "essential_inliers": int(np.sum(corr.source[idx[inl]] == k))}
                             for k in ("flow", "sift")}
    if counts["used"] < 8:
        raise EstimationError(f"only {counts['used']} usable correspondences (need 8): "
                              f"{counts['rejected']}; the images may not overlap")
    shapes = {} if corr.cov1_px is None else {"cov1_px": corr.cov1_px[idx], "cov2_px": corr.cov2_px[idx]}
    return Inliers(idx=idx, x1_px=corr.x1_px[idx], x2_px=corr.x2_px[idx], x1_n=x1_n, x2_n=x2_n,
                   essential=inl, **shapes), counts


def sample_reasons(corr: Correspondences, inl: Inliers, used: np.ndarray) -> np.ndarray:
    """(N,) str: why each sample is not used (see PairResult.reason); "" for the used ones.
    A sample outside image 2 has no forward-backward error (corr.fb_error_px is NaN)."""
    reason = np.where(np.isfinite(corr.fb_error_px), "forward_backward", "out_of_image").astype("<U16")
    reason[inl.idx] = "off_homography"
    reason[inl.idx[~inl.essential]] = "robust_outlier"
    reason[used] = ""
    return reason


def intrinsics_std(cal1: Calibration, cal2: Calibration, shared: bool,
                   options: RunOptions) -> IntrinsicsStd:
    """Each camera's intrinsics std: from its calibration file, else ``--calib-std``."""
    given = None if options.calib_std is None else np.asarray(options.calib_std, float)
    def std(cal):
        return cal.std if cal.std is not None else given
    return IntrinsicsStd(std1=std(cal1), std2=std(cal2), shared=shared)


def mean_focal(cal1: Calibration, cal2: Calibration) -> float:
    """Mean focal length of both cameras in pixels (converts pixel thresholds to focal units)."""
    return 0.25 * (sum(cal1.focal_px) + sum(cal2.focal_px))


def warnings_for(motion: MotionResult, degenerate: bool, est: Estimate) -> list[str]:
    """One line for each thing the user must know about this estimate (each said once)."""
    out, internals = [], est.internals
    if est.configuration is not None and est.configuration.configuration in ("planar", "pure_rotation"):
        out.append(f"{est.configuration.configuration.replace('_', ' ')} scene: the motion comes from "
                   "the homography; the paper's linear estimate is not determined here")
    if "planar_ambiguous" in motion.flags:
        out.append("two decompositions of the plane's homography fit equally well: R and T-hat "
                   "may be the other one (the report gives both)")
    if degenerate:
        out.append("degenerate or nearly degenerate configuration: the estimates are unreliable")
    if "negative_depths" in motion.flags:
        out.append("some reconstructed points lie behind a camera")
    if "small_e9" in motion.flags:
        out.append("Tsai-Huang's e9 = 1 normalisation is unreliable here (|e9| of the data's E is "
                   "small): T_z and R may be far off; use --algorithm weng")
    if "rotation_from_nearest" in motion.flags:
        out.append(f"L-T's W is not a rotation (max |W W^T - I| = {internals.orthogonality_error:.3g}); "
                   "R, its axis and angle are those of the nearest rotation")
    return out


def run_pair(image1: str | Path, image2: str | Path, calib1: Calibration,
             calib2: Calibration | None = None, options: RunOptions = RunOptions(),
             progress: Callable[[str], None] | None = None) -> PairResult:
    """Motion and structure between two images.  -> PairResult.

    image1, image2: paths; calib1: Calibration of image 1 (and of image 2 unless calib2).
    progress: optional callable(stage: str) told when each stage starts.
    Raises ImageError / InputError for bad input, EstimationError when fewer than 8
    correspondences survive or the images are identical.  A degenerate configuration is not
    an error: ``degenerate`` is set and the caller decides.
    """
    stage = _Stages(progress)
    with stage("load"):
        g1, g2, rgb1, cal1, cal2 = load_pair(image1, image2, calib1, calib2, options.max_pixels)
        check_grid(options.grid, g1.shape[1], g1.shape[0])
    with stage("flow"):
        corr = find_correspondences(g1, g2, grid=options.grid, method=options.flow,
                                    preset=options.preset, max_side=options.max_side,
                                    fb_threshold_px=options.fb_threshold_px,
                                    guidance=options.guidance, sampling=options.sampling,
                                    fb_check=options.fb_check, seed=options.seed,
                                    sparse=options.sparse)
    with stage("rejection"):
        inl, counts = reject_outliers(corr, cal1, cal2, options)

    f_mean = mean_focal(cal1, cal2)
    with stage("motion"):
        est = estimate(inl, len(corr.x1_px), cal1, cal2, options, options.alpha_px / f_mean,
                       options.ransac_threshold_px / f_mean, f_mean,
                       intrinsics_std(cal1, cal2, calib2 is None, options))
    motion, errors = est.motion, est.errors
    counts["used"] = int(est.used.sum())
    if est.configuration is not None and est.configuration.configuration != "general":
        counts["rejected"]["off_homography"] = max(0, int(inl.essential.sum()) - counts["used"]) \
            if est.configuration.configuration != "degenerate" else 0
    degenerate = bool(any(c is not None and c.degenerate for c in (errors, est.linear_errors))
                      or "rank_deficient" in motion.flags and est.linear_determined
                      or est.configuration is not None and est.configuration.configuration == "degenerate")
    warnings = warnings_for(motion, degenerate, est)

    cross = None
    if options.crosscheck:
        with stage("crosscheck"):
            x1u, x2u = inl.x1_n[inl.essential], inl.x2_n[inl.essential]
            cross = compare_with_colmap(motion, errors, x1u, x2u, cal1, cal2,
                                        options.ransac_threshold_px,
                                        compare_translation=est.linear_determined)
            if cross.disagrees:
                warnings.append(cross.warning())

    used = est.used
    reason = sample_reasons(corr, inl, used)
    xy = np.clip(np.round(corr.x1_px[used]).astype(int), 0, [g1.shape[1] - 1, g1.shape[0] - 1])
    overlay, scale = thumbnail(rgb1, OVERLAY_SIDE)
    return PairResult(
        image1=str(image1), image2=str(image2), calib1=cal1, calib2=cal2, options=options,
        x1_px=corr.x1_px, x2_px=corr.x2_px, used=used, reason=reason, counts=counts, motion=motion,
        errors=errors, noise_errors=est.noise_errors, calibration_errors=est.calibration_errors,
        noise=est.noise, degenerate=degenerate,
        rotation_method=est.rotation_method, configuration=est.configuration,
        linear=est.linear, linear_errors=est.linear_errors, linear_determined=est.linear_determined,
        linear_solution=est.linear_solution, internals=est.internals, crosscheck=cross,
        colours=rgb1[xy[:, 1], xy[:, 0]], overlay=overlay, overlay_scale=scale,
        timing_s=stage.timing_s, warnings=tuple(warnings))


def thumbnail(rgb: np.ndarray, max_side: int) -> tuple[np.ndarray, float]:
    """rgb (H, W, 3) reduced to at most max_side px (INTER_AREA).  -> (image, scale <= 1)."""
    import cv2
    s = min(1.0, max_side / max(rgb.shape[:2]))
    if s >= 1.0:
        return rgb, 1.0
    return cv2.resize(rgb, None, fx=s, fy=s, interpolation=cv2.INTER_AREA), s

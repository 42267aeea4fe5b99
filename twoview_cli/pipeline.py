"""run_pair: the one path from two image files to motion, structure and estimated errors,
shared by ``twoview run`` and ``twoview batch``.  Silent: no printing, progress by callback."""

import time
from dataclasses import dataclass, field

import numpy as np

from .camera import load_image
from .errors import EstimationError, InputError
from .run_options import RunOptions


@dataclass
class PairResult:
    """Everything one pair produced.  Coordinates: x*_px pixels of the input images, x*_n
    calibrated.  ``motion``: MotionResult on the used (inlier) points; ``cov``:
    MotionCovariance or None (baselines); ``sigma_px``/``sigma_source``: the noise level used.
    ``linear``/``linear_cov``: the Section II solution and its Section III covariance when
    ``motion`` is its Sampson refinement (else None)."""

    image1: str
    image2: str
    calib1: object
    calib2: object
    options: RunOptions
    x1_px: np.ndarray
    x2_px: np.ndarray
    used: np.ndarray
    counts: dict
    motion: object
    cov: object
    sigma_px: float
    sigma_source: str
    degenerate: bool
    crosscheck: "dict | None"
    colours: np.ndarray
    image1_rgb: np.ndarray
    linear: object = None
    linear_cov: object = None
    timing_s: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)


def estimate_sigma_px(motion, f1, f2):
    """Noise std in pixels from the residuals of the fitted motion.

    Each point gives 4 coordinates and costs 3 (its 3-D position); the motion costs 5: the
    residual sum ``sum(d_i^2 + d'_i^2)`` has n - 5 degrees of freedom.  Residuals are converted
    from focal units with the mean focal length of each image.
    """
    d = motion.residuals
    n = len(d)
    ss = np.sum((d[:, 0] * f1) ** 2 + (d[:, 1] * f2) ** 2)
    return float(np.sqrt(ss / max(n - 5, 1)))


def run_pair(image1, image2, calib1, calib2=None, options=RunOptions(), progress=None):
    """Motion and structure between two images.  -> PairResult.

    image1, image2: paths; calib1: Calibration of image 1 (and of image 2 unless calib2).
    progress: optional callable(stage: str) told when each stage starts.
    Raises ImageError / InputError for bad input, EstimationError when fewer than 8
    correspondences survive or the images are identical.  A degenerate configuration is not
    an error: ``degenerate`` is set and the caller decides.
    """
    from .correspondences import essential_inliers, find_correspondences
    from .motion import ALGORITHMS
    from .motion.covariance import motion_covariance
    from .motion.refine import refine_motion, refined_covariance

    say = progress or (lambda stage: None)
    t = {}
    t0 = time.perf_counter()
    say("load")
    g1, c1 = load_image(image1, options.max_pixels)
    g2, _ = load_image(image2, options.max_pixels)
    if calib2 is None and g1.shape != g2.shape:
        raise InputError(f"{image1} is {g1.shape[1]}x{g1.shape[0]} but {image2} is "
                         f"{g2.shape[1]}x{g2.shape[0]}; give --calib2 for the second camera")
    cal1 = calib1.scaled_to(g1.shape[1], g1.shape[0])
    cal2 = (calib2 or calib1).scaled_to(g2.shape[1], g2.shape[0])
    if g1.shape == g2.shape and np.array_equal(g1, g2):
        raise EstimationError("the two images are identical: there is no motion to estimate")
    t["load"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("flow")
    corr = find_correspondences(g1, g2, grid=options.grid, method=options.flow,
                                preset=options.preset, max_side=options.max_side,
                                fb_threshold_px=options.fb_threshold_px)
    t["flow"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("rejection")
    idx = np.flatnonzero(corr.keep)
    x1_n = cal1.undistort(corr.x1_px[idx])
    x2_n = cal2.undistort(corr.x2_px[idx])
    f_mean = 0.25 * (sum(cal1.focal_px) + sum(cal2.focal_px))
    inl = essential_inliers(x1_n, x2_n, options.ransac_threshold_px / f_mean, options.seed)
    used = np.zeros(len(corr.x1_px), bool)
    used[idx[inl]] = True
    counts = {"sampled": int(len(corr.x1_px)),
              "rejected": {**corr.rejected, "robust_outlier": int(len(idx) - inl.sum())},
              "used": int(used.sum())}
    t["rejection"] = time.perf_counter() - t0
    if counts["used"] < 8:
        raise EstimationError(f"only {counts['used']} usable correspondences (need 8): "
                              f"{counts['rejected']}; the images may not overlap")

    t0 = time.perf_counter()
    say("motion")
    x1u, x2u = x1_n[inl], x2_n[inl]
    fn = ALGORITHMS[options.algorithm]
    kw = {"rotation_method": options.rotation_method} if options.algorithm == "weng" else {}
    motion = fn(x1u, x2u, alpha=options.alpha_px / f_mean, **kw)
    t["motion"] = time.perf_counter() - t0
    linear = None
    if options.refine and options.algorithm == "weng" and motion.T is not None:
        t0 = time.perf_counter()
        say("refine")
        linear, motion = motion, refine_motion(x1u, x2u, motion, alpha=options.alpha_px / f_mean)
        t["refine"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("covariance")
    warnings = []
    if options.sigma == "auto":
        if motion.residuals is None:
            raise EstimationError("the translation vanishes, so sigma cannot be estimated from "
                                  "residuals; give --sigma PIXELS")
        sigma_px = estimate_sigma_px(motion, np.mean(cal1.focal_px), np.mean(cal2.focal_px))
        source = "auto: reprojection residuals of the corrected points, n - 5 degrees of freedom"
    else:
        sigma_px, source = float(options.sigma), "given"
    cov = linear_cov = None
    if options.algorithm == "weng":
        (fx1, fy1), (fx2, fy2) = cal1.focal_px, cal2.focal_px
        noise = {"cov1": np.diag([(sigma_px / fx1) ** 2, (sigma_px / fy1) ** 2]),
                 "cov2": np.diag([(sigma_px / fx2) ** 2, (sigma_px / fy2) ** 2])}
        if linear is None:
            cov = motion_covariance(x1u, x2u, motion, **noise)
        else:
            cov = refined_covariance(x1u, x2u, motion, **noise)
            linear_cov = motion_covariance(x1u, x2u, linear, **noise)
    degenerate = bool(any(c is not None and c.degenerate for c in (cov, linear_cov))
                      or "rank_deficient" in motion.flags)
    if degenerate:
        warnings.append("degenerate or nearly degenerate configuration: the estimates are unreliable")
    if "negative_depths" in motion.flags:
        warnings.append("some reconstructed points lie behind a camera")
    t["covariance"] = time.perf_counter() - t0

    cross = None
    if options.crosscheck:
        t0 = time.perf_counter()
        say("crosscheck")
        cross = crosscheck(motion, cov, x1u, x2u, cal1, cal2, options.ransac_threshold_px)
        if cross and cross["disagrees"]:
            warnings.append("pycolmap disagrees with twoview by more than the estimated errors allow")
        t["crosscheck"] = time.perf_counter() - t0

    xy = np.clip(np.round(corr.x1_px[used]).astype(int), 0, [g1.shape[1] - 1, g1.shape[0] - 1])
    colours = c1[xy[:, 1], xy[:, 0]]
    return PairResult(str(image1), str(image2), cal1, cal2, options, corr.x1_px, corr.x2_px, used,
                      counts, motion, cov, sigma_px, source, degenerate, cross, colours, c1,
                      linear, linear_cov, t, warnings)


def crosscheck(motion, cov, x1_n, x2_n, cal1, cal2, threshold_px):
    """Compare with pycolmap; ``disagrees`` when a difference exceeds 3 estimated std (or
    1 degree without an error estimate).  -> dict or None when COLMAP finds no pose."""
    from .crosscheck import colmap_relative_pose
    from .metrics import rotation_error_deg, translation_error_deg
    got = colmap_relative_pose(x1_n, x2_n, cal1.K, (cal1.width, cal1.height), cal2.K,
                               (cal2.width, cal2.height), threshold_px)
    if got is None:
        return {"tool": "pycolmap", "rotation_diff_deg": None, "translation_diff_deg": None,
                "inliers": 0, "disagrees": True}
    R, t, n_in = got
    dr = rotation_error_deg(motion.R, R)
    dt = translation_error_deg(motion.T, t) if motion.T is not None else None
    if cov is not None:
        lim_r, lim_t = 3 * max(cov.rotation_std_deg, 1e-3), 3 * max(cov.translation_direction_std_deg, 1e-3)
    else:
        lim_r = lim_t = 1.0
    return {"tool": "pycolmap", "rotation_diff_deg": dr, "translation_diff_deg": dt,
            "inliers": n_in, "rotation_limit_deg": lim_r, "translation_limit_deg": lim_t,
            "disagrees": bool(dr > lim_r or (dt is not None and dt > lim_t))}

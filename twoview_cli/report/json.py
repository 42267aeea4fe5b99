"""PairResult -> the versioned JSON report (``twoview.report/1``): build_report, to_json,
versions."""

import json
from functools import cache
from importlib import metadata

import numpy as np

from ..metrics import rotation_error_deg, translation_error_deg
from ..motion import LTSolution
from ..pipeline import PairResult

SCHEMA = "twoview.report/1"


@cache
def _versions() -> dict[str, str | None]:
    out = {}
    for name, dist in (("twoview", "twoview"), ("numpy", "numpy"), ("scipy", "scipy"),
                       ("opencv", "opencv-contrib-python-headless"), ("pycolmap", "pycolmap"),
                       ("open3d", "open3d-cpu")):
        try:
            out[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def versions() -> dict[str, str | None]:
    """Versions of twoview and its libraries, read from package metadata (no heavy imports)
    once per process (~20 ms: a batch worker writes a report per pair)."""
    return dict(_versions())


def _list(a):
    return None if a is None else np.asarray(a, float).tolist()


def _linear(result: PairResult) -> dict | None:
    """The Section II solution and its Section III errors when the motion is its refinement."""
    lin, c, m = result.linear, result.linear_errors, result.motion
    if lin is None:
        return None
    both_t = lin.T is not None and m.T is not None
    return {"R": _list(lin.R), "translation_direction": _list(lin.T),
            "determined": result.linear_determined,
            "rotation_angle_deg": lin.rotation_angle_deg,
            "rotation_diff_to_refined_deg": rotation_error_deg(lin.R, m.R),
            "translation_diff_to_refined_deg": translation_error_deg(lin.T, m.T) if both_t else None,
            "rotation_std_deg": None if c is None else c.rotation_std_deg,
            "translation_direction_std_deg": None if c is None else c.translation_direction_std_deg,
            "degenerate": None if c is None else c.degenerate}


def _share(c, has_t: bool) -> dict | None:
    return None if c is None else {
        "rotation_std_deg": c.rotation_std_deg,
        "translation_direction_std_deg": c.translation_direction_std_deg if has_t else None}


def _shares(result: PairResult) -> dict:
    """The estimated errors' parts: image noise and the calibration's uncertainty (None when
    the intrinsics' std are unknown); they add in quadrature to the totals."""
    has_t = result.motion.T is not None
    return {"image_noise": _share(result.noise_errors, has_t),
            "calibration": _share(result.calibration_errors, has_t)}


def build_report(result: PairResult) -> dict:
    """The report dict of one pair (see README for the schema)."""
    m, c = result.motion, result.errors
    f = 0.5 * (np.mean(result.calib1.focal_px) + np.mean(result.calib2.focal_px))
    err = {"sigma_px": result.noise.sigma_px, "sigma_source": result.noise.source,
           "noise_model": result.noise.kind, "correlation_inflation": result.noise.inflation,
           "block_check": None if result.noise.check is None else result.noise.check.to_dict(),
        "shares": _shares(result),
           "E_rel": None, "T_rel": None, "R_rel": None, "rotation_angle_std_deg": None,
           "rotation_std_deg": None, "translation_direction_std_deg": None,
           "rotation_vector_covariance": None, "rotation_covariance_rad2": None,
           "translation_direction_covariance": None, "rotation_translation_covariance": None,
           "eigenvalue_ratio": None,
           "degenerate": result.degenerate}
    if c is not None:
        has_t = m.T is not None
        err.update(E_rel=c.E_rel if has_t else None, T_rel=c.T_rel if has_t else None, R_rel=c.R_rel,
                   rotation_angle_std_deg=c.rotation_angle_std_deg,
                   rotation_std_deg=c.rotation_std_deg,
                   translation_direction_std_deg=c.translation_direction_std_deg if has_t else None,
                   rotation_vector_covariance=_list(c.cov_rotvec),
                   rotation_covariance_rad2=_list(c.cov_omega),
                   translation_direction_covariance=_list(c.cov_T) if has_t else None,
                   rotation_translation_covariance=_list(c.cov_omega_T) if has_t else None,
                   eigenvalue_ratio=None if result.linear_solution is None
                   else result.linear_solution.eigenvalue_ratio)
    return {
        "schema": SCHEMA,
        "images": [result.image1, result.image2],
        "calibration": [result.calib1.to_dict(), result.calib2.to_dict()],
        "options": result.options.to_dict(),
        "options_used": result.options_used.to_dict(),
        "versions": versions(),
        "correspondences": result.counts,
        "configuration": None if result.configuration is None else result.configuration.to_dict(),
        "overlap": result.overlap.to_dict(),
        "conditioning": None if result.conditioning is None else result.conditioning.to_dict(),
        "motion": {
            "convention": "x2 = R @ x1 + T (camera 1 to camera 2)",
            "algorithm": m.algorithm, "rotation_method": result.rotation_method,
            "R": _list(m.R), "translation_direction": _list(m.T),
            "rotation_axis": _list(m.rotation_axis), "rotation_angle_deg": m.rotation_angle_deg,
            "rotation_vector_rad": _list(m.rotvec), "translation_vanishes": m.translation_vanishes,
            "flags": list(m.flags),
            "W": _list(result.internals.W) if isinstance(result.internals, LTSolution) else None,
            "linear": _linear(result),
        },
        "estimated_errors": err,
        "image_error": {"focal_units": None if np.isnan(m.image_error) else m.image_error,
                        "pixels": None if np.isnan(m.image_error) else m.image_error * f,
                        "pixel_width_focal_units": 1.0 / f},
        "crosscheck": None if result.crosscheck is None else result.crosscheck.to_dict(),
        "warnings": list(result.warnings),
        "timing_s": dict(result.timing_s),
        "outputs": {},
    }


def to_json(report: dict) -> str:
    return json.dumps(report, indent=2, allow_nan=False) + "\n"

"""PairResult -> the versioned JSON report (``twoview.report/1``) and the text table
(like Table I of Weng et al. 1989, plus estimated errors)."""

import json
from importlib import metadata

import numpy as np

from .configuration import describe as describe_evidence
from .metrics import rotation_error_deg, translation_error_deg
from .motion import LTSolution
from .pipeline import PairResult

SCHEMA = "twoview.report/1"


def versions() -> dict[str, str | None]:
    """Versions of twoview and its libraries, read from package metadata (no heavy imports)."""
    out = {}
    for name, dist in (("twoview", "twoview"), ("numpy", "numpy"), ("scipy", "scipy"),
                       ("opencv", "opencv-contrib-python-headless"), ("pycolmap", "pycolmap"),
                       ("open3d", "open3d-cpu")):
        try:
            out[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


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
           "correlation_inflation": result.noise.inflation,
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
        "versions": versions(),
        "correspondences": result.counts,
        "configuration": None if result.configuration is None else result.configuration.to_dict(),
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


def _vec(v):
    return "  ".join(f"{x: .6f}" for x in v)


def format_text(report: dict) -> str:
    """Human-readable table (stdout)."""
    m, e, ie, c = report["motion"], report["estimated_errors"], report["image_error"], report["correspondences"]
    lines = [f"twoview {report['versions']['twoview']}   {report['images'][0]} -> {report['images'][1]}",
             f"algorithm: {m['algorithm']} (rotation {m['rotation_method']})   x2 = R x1 + T", ""]
    rej = ", ".join(f"{k.replace('_', '-')} {v}" for k, v in c["rejected"].items())
    lines.append(f"correspondences    {c['sampled']} sampled, {c['used']} used (rejected: {rej})")
    if report["configuration"] is not None:
        lines.append(f"configuration      {describe_evidence(report['configuration'])}")
    t = m["translation_direction"]
    lines.append("translation        " + (_vec(t) if t is not None else "T ~ 0 (vanishes)"))
    if m["W"] is not None:
        lines.append("L-T matrix W       not a rotation; the axis and angle below are those of "
                     "the nearest rotation")
    lines.append("rotation axis      " + _vec(m["rotation_axis"]))
    lines.append(f"rotation angle     {m['rotation_angle_deg']:.6f} deg")
    if ie["focal_units"] is not None:
        lines.append(f"image error        {ie['focal_units']:.6f} focal units = {ie['pixels']:.3f} px"
                     f"   (pixel width {ie['pixel_width_focal_units']:.6f})")
    lines.append("")
    lines.append(f"sigma              {e['sigma_px']:.3f} px ({e['sigma_source']}); variance x "
                 f"{e['correlation_inflation']:.2f} for the residuals' spatial correlation")
    if e["R_rel"] is not None:
        lines.append(f"estimated error R  {e['R_rel']:.2e} relative, {e['rotation_std_deg']:.4f} deg"
                     f" (angle std {e['rotation_angle_std_deg']:.4f} deg)")
        if e["T_rel"] is not None:
            lines.append(f"estimated error T  {e['T_rel']:.2e} relative, "
                         f"{e['translation_direction_std_deg']:.4f} deg")
            lines.append(f"estimated error E  {e['E_rel']:.2e} relative"
                         + (f"   (lambda1/lambda2 {e['eigenvalue_ratio']:.3f})" if e["eigenvalue_ratio"] is not None else ""))
        sh = e["shares"]
        if sh["calibration"] is not None:
            parts = [(k.replace("_", " "), v) for k, v in sh.items()]
            lines.append("error shares       " + "; ".join(
                f"{k} R {v['rotation_std_deg']:.4f} deg" + (
                    f", T {v['translation_direction_std_deg']:.4f} deg"
                    if v["translation_direction_std_deg"] is not None else "") for k, v in parts))
    else:
        lines.append("estimated errors   not available for this algorithm (Weng et al. only)")
    lin = m["linear"]
    if lin is not None and not lin["determined"]:
        lines.append(f"linear (Sec. II)   not determined by this configuration (differs by "
                     f"{lin['rotation_diff_to_refined_deg']:.4f} deg in R)")
    elif lin is not None:
        lines.append(f"linear (Sec. II)   differs from the refined by {lin['rotation_diff_to_refined_deg']:.4f} deg "
                     f"(R), {lin['translation_diff_to_refined_deg']:.4f} deg (T); its Sec. III std "
                     f"{lin['rotation_std_deg']:.4f} / {lin['translation_direction_std_deg']:.4f} deg")
    if e["R_rel"] is not None:        # a verdict needs an error estimate
        lines.append("verdict            " + ("DEGENERATE or nearly degenerate" if e["degenerate"]
                                              else "well conditioned"))
    x = report["crosscheck"]
    if x is not None:
        lines.append(f"cross-check        {x['tool']} on {x['correspondences']}, {x['inliers']} inliers")
    if x is not None and x["rotation_diff_deg"] is not None:
        td, chi2 = x["translation_diff_deg"], x["chi2"]
        lines.append(f"                   rotation {x['rotation_diff_deg']:.4f} deg, translation "
                     + (f"{td:.4f} deg" if td is not None else "n/a")
                     + (f", chi2 {chi2:.1f} (limit {x['chi2_limit']:.1f}, {x['dof']} dof)"
                        if chi2 is not None else "")
                     + ("  DISAGREES" if x["disagrees"] else "  agrees"))
    lines.append("time               " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in report["timing_s"].items()))
    for w in report["warnings"]:
        lines.append(f"warning: {w}")
    for k, p in report["outputs"].items():
        lines.append(f"wrote {k:<14s} {p}")
    return "\n".join(lines)

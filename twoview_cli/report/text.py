"""The report dict -> the text table on stdout (like Table I of Weng et al. 1989, plus
estimated errors)."""

from ..configuration import describe as describe_evidence


def _vec(v):
    return "  ".join(f"{x: .6f}" for x in v)


def format_text(report: dict) -> str:
    """Human-readable table (stdout): the motion (Table I's rows), the estimated errors and
    the verdict, the cross-check, timings, warnings and the files written."""
    m = report["motion"]
    lines = [f"twoview {report['versions']['twoview']}   {report['images'][0]} -> {report['images'][1]}",
             f"algorithm: {m['algorithm']} (rotation {m['rotation_method']})   x2 = R x1 + T", ""]
    lines += _motion_lines(report) + [""] + _error_lines(report) + _check_lines(report)
    lines.append("time               " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in report["timing_s"].items()))
    lines += [f"warning: {w}" for w in report["warnings"]]
    lines += [f"wrote {k:<14s} {p}" for k, p in report["outputs"].items()]
    return "\n".join(lines)


def _motion_lines(report: dict) -> list[str]:
    """Correspondences, configuration, T-hat, the rotation's axis and angle, image error."""
    m, ie, c = report["motion"], report["image_error"], report["correspondences"]
    lines = []
    rej = ", ".join(f"{k.replace('_', '-')} {v}" for k, v in c["rejected"].items())
    if c.get("trimmed"):
        rej += f", of them {c['trimmed']} trimmed after the fit"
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
    return lines


def _error_lines(report: dict) -> list[str]:
    """sigma, the estimated errors and their shares, the linear estimate, the verdict."""
    m, e = report["motion"], report["estimated_errors"]
    lines = [f"sigma              {e['sigma_px']:.3f} px ({e['sigma_source']}); variance x "
             f"{e['correlation_inflation']:.2f} for the residuals' spatial correlation"]
    if (b := e.get("block_check")) is not None:
        t = ("" if b["translation_ratio"] is None
             else f", T {b['translation_ratio']:.2f} (limit {b['translation_limit']:.2f})")
        lines.append(f"block check        {b['blocks']} spatial blocks: std x {b['rotation_ratio']:.2f} R "
                     f"(limit {b['rotation_limit']:.2f}){t} of the model's: "
                     + ("within" if b["widening"] == 1.0 else f"bars widened x{b['widening'] ** 0.5:.2f}"))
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
        x = report["crosscheck"]
        lines.append("verdict            " + (
            "DEGENERATE or nearly degenerate" if e["degenerate"]
            else "well conditioned, but the cross-check DISAGREES" if x is not None and x["disagrees"]
            else "well conditioned"))
    return lines


def _check_lines(report: dict) -> list[str]:
    """The cross-check: what it used, the differences, the chi-square test, the verdict."""
    x, lines = report["crosscheck"], []
    if x is not None:
        via = "" if x.get("geometry", "essential") == "essential" else f" ({x['geometry'].replace('_', ' ')})"
        lines.append(f"cross-check        {x['tool']}{via} on {x['correspondences']}, {x['inliers']} inliers")
    if x is not None and x["rotation_diff_deg"] is not None:
        td, chi2 = x["translation_diff_deg"], x["chi2"]
        lines.append(f"                   rotation {x['rotation_diff_deg']:.4f} deg, translation "
                     + (f"{td:.4f} deg" if td is not None else "n/a")
                     + (f", chi2 {chi2:.1f} (limit {x['chi2_limit']:.1f}, {x['dof']} dof)"
                        if chi2 is not None else "")
                     + ("  DISAGREES" if x["disagrees"] else "  agrees"))
    return lines

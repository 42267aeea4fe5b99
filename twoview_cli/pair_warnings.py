"""The warnings of a pair's result: one line for each thing the user must know about the
estimate (the configuration, its flags, weak evidence), each said once."""

from .conditioning import Conditioning
from .estimation import Estimate
from .motion import MotionResult


def warnings_for(motion: MotionResult, degenerate: bool, est: Estimate,
                 conditioning: Conditioning | None = None) -> list[str]:
    """One line for each thing the user must know about this estimate (each said once)."""
    out, internals = list(est.warnings), est.internals
    if est.configuration is not None and est.configuration.configuration in ("planar", "pure_rotation"):
        out.append(f"{est.configuration.configuration.replace('_', ' ')} scene: the motion comes from "
                   "the homography; the paper's linear estimate is not determined here")
    ev = est.configuration
    if ev is not None and ev.configuration == "near_planar":
        out.append(f"near planar: a homography explains {ev.h_e_ratio:.0%} of E's inliers and "
                   f"{ev.near_planar_reason}; the motion is the homography's "
                   f"({ev.homography_configuration.replace('_', ' ')}), and may be wrong if the "
                   "scene is not one plane")
    if ev is not None and ev.focal_mismatch and ev.configuration in ("pure_rotation", "near_planar"):
        out.append(f"pure rotation if f ~ {ev.focal_for_rotation_px:.0f} px; the calibration says "
                   f"{ev.focal_px:.0f} px: the homography is no rotation under the calibration, "
                   "whose focal length is likely wrong (the rotation reported uses the calibration)")
    if "planar_undecided" in motion.flags:
        out.append("two decompositions of the plane's homography fit equally well and both "
                   "planes face both cameras: two views cannot tell which is the motion (the "
                   "report gives both)")
    elif "planar_ambiguous" in motion.flags:
        out.append("two decompositions of the plane's homography fit equally well: R and T-hat "
                   "may be the other one (the report gives both)")
    weak = conditioning is not None and conditioning.weak
    if degenerate:
        out.append("degenerate or nearly degenerate configuration: the estimates are unreliable"
                   + (f" ({'; '.join(conditioning.reasons)})" if weak else ""))
    if "negative_depths" in motion.flags and not weak:
        out.append("some reconstructed points lie behind a camera")
    if "small_e9" in motion.flags:
        out.append("Tsai-Huang's e9 = 1 normalisation is unreliable here (|e9| of the data's E is "
                   "small): T_z and R may be far off; use --algorithm weng")
    if "rotation_from_nearest" in motion.flags:
        out.append(f"L-T's W is not a rotation (max |W W^T - I| = {internals.orthogonality_error:.3g}); "
                   "R, its axis and angle are those of the nearest rotation")
    return out

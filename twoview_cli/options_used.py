"""What a run actually used, as against what it was asked (report.json ``options_used``), and
the warnings where the two differ.

``options`` in the report records the resolved options; some cannot apply in every case:
the homography guidance falls back to plain flow when SIFT finds too few matches, the DIS
preset means nothing to Farneback, Tsai-Huang and L-T are not refined (so ``--loss`` does
not apply), the reported R is the refinement's whatever ``--rotation-method`` (which shapes
the linear estimate only), and the homography paths take no refinement.  The CLI refuses the
combinations a user asked for explicitly that cannot apply (cli/options.py); this records
the rest.
"""

from dataclasses import asdict, dataclass
from typing import Any

from .motion import ESTIMATORS
from .run_options import RunOptions


@dataclass(frozen=True)
class OptionsUsed:
    """The options as they took effect (report.json ``options_used``): flow, preset (None for
    Farneback), guidance ("homography", or "none" when not asked or fallen back, with
    guidance_fallback True in the latter case), algorithm, path ("general" or "homography"),
    refine, loss (None unless refined), rotation_method (of the reported R),
    linear_rotation_method (of the Section II estimate), noise ("structure" or "isotropic"),
    correlated_noise, correlation_inflation, calibration_share; thresholds_px: the pixel
    thresholds in the image's full-size pixels (RunOptions.at_flow_scale)."""

    flow: str
    preset: str | None
    guidance: str
    guidance_fallback: bool
    algorithm: str
    path: str
    refine: bool
    loss: str | None
    rotation_method: str
    linear_rotation_method: str
    noise: str
    correlated_noise: bool
    correlation_inflation: float
    calibration_share: bool
    thresholds_px: dict

    def to_dict(self) -> dict:
        return asdict(self)


def options_used(options: RunOptions, est: Any, guidance: Any) -> OptionsUsed:
    """The options as they took effect: options with their thresholds in full-size pixels
    (RunOptions.at_flow_scale), est an estimation.Estimate, guidance the
    correspondences.Guidance (None: none computed).  -> OptionsUsed."""
    general = bool(est.linear_determined)
    refined = general and est.linear is not None
    guided = guidance is not None and guidance.kind in ("homography", "interpolated")
    own_rotation = ESTIMATORS[options.algorithm].rotation
    noise = est.noise
    return OptionsUsed(
        flow=options.flow, preset=options.preset if options.flow == "dis" else None,
        guidance=guidance.kind if guided else "none",
        guidance_fallback=bool(options.guidance != "none" and not guided),
        algorithm=options.algorithm, path="general" if general else "homography",
        refine=bool(refined), loss=options.loss if refined else None,
        rotation_method="sampson refinement" if refined else est.rotation_method,
        linear_rotation_method=own_rotation or options.rotation_method,
        noise="structure" if noise.cov1_n.ndim == 3 else "isotropic",
        correlated_noise=bool(options.correlated_noise and (general or noise.inflation != 1.0)),
        correlation_inflation=float(noise.inflation),
        calibration_share=est.calibration_errors is not None,
        thresholds_px={"forward_backward": options.fb_threshold_px, "ransac": options.ransac_threshold_px,
                       "alpha": options.alpha_px, "min_parallax": options.min_parallax_px})


def option_warnings(options: RunOptions, used: OptionsUsed, guidance: Any) -> list[str]:
    """One line per option that did not take effect as asked."""
    out = []
    if used.guidance_fallback:
        m, i = (0, 0) if guidance is None else (guidance.matches, guidance.inliers)
        out.append(f"the guidance fell back to plain flow ({m} SIFT matches, {i} "
                   "homography inliers): wide baselines may not be followed")
    if options.noise == "structure" and used.noise != "structure" and used.path == "general":
        out.append("the structure-tensor noise model was not available here: isotropic noise used")
    return out

"""RunOptions: every option of one pair's run, recorded in its report."""

from dataclasses import asdict, dataclass, replace


@dataclass(frozen=True)
class RunOptions:
    """Every option of a run (recorded in the report).

    grid: samples (columns, rows).  The default 40 x 30 puts samples ~38 px apart at 1536 x
    1024 (almost five DIS patches of 8 px); the correlation left between neighbours is
    measured per pair (noise.correlation_inflation, ``correlated_noise``).
    max_side, guidance, sampling, sparse, fb_check: the correspondence stage (correspondences/);
    noise: "structure" (per-point covariances) or "isotropic"; loss: the Sampson refinement's
    loss, "squared" or "cauchy" (motion/robust.py; not the default: bench/README.md); configuration,
    max_h_inlier_ratio, min_parallax_px: the scene's verdict (configuration.py); calib_std:
    intrinsics' std for calibrations without them; colmap, remove_outliers, normals, html: exports
    (html: report.html, report/html.py).

    The pixel thresholds (fb_threshold_px, ransac_threshold_px, alpha_px, min_parallax_px) are
    pixels of the flow's resolution (--max-side), where the correspondences are measured: the
    same as the image's own pixels up to max_side, and at_flow_scale gives them in full-size
    pixels for larger images (a threshold of 1 full-size pixel of a 6000 px photograph, 0.26
    px of its 1536 px flow, kept the samples with the smallest errors and left error bars that
    closure found too small: bench/README.md, "Pixel thresholds at the flow's resolution").
    """

    flow: str = "dis"
    preset: str = "medium"
    grid: tuple = (40, 30)
    max_side: "int | None" = 1536
    guidance: str = "auto"
    sampling: str = "spread"
    sparse: str = "auto"
    fb_check: str = "lk"
    noise: str = "structure"
    fb_threshold_px: float = 1.0
    ransac_threshold_px: float = 1.0
    algorithm: str = "weng"
    rotation_method: str = "w"
    sigma: "float | str" = "auto"
    alpha_px: float = 1.0
    refine: bool = True
    loss: str = "squared"              # the refinement's loss: "squared" or "cauchy" (motion/robust.py)
    crosscheck: bool = True
    seed: int = 0
    correlated_noise: bool = True
    configuration: str = "auto"
    max_h_inlier_ratio: float = 0.94
    min_parallax_px: float = 1.0
    calib_std: tuple[float, ...] | None = None
    colmap: bool = False
    remove_outliers: bool = False
    normals: bool = False
    html: bool = True                  # report.html beside report.json (report/html.py)
    max_pixels: int = 100_000_000      # images declaring more pixels are refused unread

    def at_flow_scale(self, scale: float) -> "RunOptions":
        """These options with the pixel thresholds in full-size pixels of an image the flow
        runs at ``scale`` times (flow_resolution.flow_scale: 1 up to max_side)."""
        if scale == 1.0:
            return self
        return replace(self, fb_threshold_px=self.fb_threshold_px / scale,
                       ransac_threshold_px=self.ransac_threshold_px / scale,
                       alpha_px=self.alpha_px / scale, min_parallax_px=self.min_parallax_px / scale)

    def to_dict(self) -> dict:
        """The options as recorded in reports and batch completion markers (JSON types)."""
        d = asdict(self)
        d["grid"] = list(self.grid)
        d["calib_std"] = None if self.calib_std is None else list(self.calib_std)
        return d

"""Shared option parsing: every value is checked here (finite, in range, sizes that fit), so a
bad option is a usage error (exit 2, one line) before any work starts."""

import math
import os
import re
from pathlib import Path

import click

from ..calibration.images import DEFAULT_MAX_PIXELS, MIN_SIDE

MAX_GRID_SIDE = 1000           # samples per grid side
MAX_GRID_SAMPLES = 250_000     # samples in all
MAX_PIXELS_RANGE = (MIN_SIDE * MIN_SIDE, 10 ** 12)
MAX_SIDE_RANGE = (MIN_SIDE, 1_000_000)
SEED_MAX = 2 ** 31 - 1         # OpenCV's RNG seeds are int32


class StdList(click.ParamType):
    """``FX,FY,CX,CY[,K1,...]``: standard deviations of the intrinsics (finite, >= 0)."""

    name = "FX,FY,CX,CY[,K1,...]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            v = tuple(float(x) for x in str(value).split(","))
        except ValueError:
            self.fail(f"{value!r} is not a comma-separated list of numbers", param, ctx)
        if not 1 <= len(v) <= 18 or not all(math.isfinite(x) and x >= 0 for x in v):
            self.fail("give 1 to 18 finite, non-negative standard deviations (fx, fy, cx, cy, "
                      "then the distortion coefficients in OpenCV's order)", param, ctx)
        return v


class FiniteFloat(click.ParamType):
    """A finite float in [min, max] (open ends with min_open / max_open): unlike
    click.FloatRange, NaN and infinity are refused."""

    name = "NUMBER"

    def __init__(self, min=None, max=None, min_open=False, max_open=False):
        self.min, self.max, self.min_open, self.max_open = min, max, min_open, max_open

    def _range(self):
        lo = "" if self.min is None else f"{self.min:g} {'<' if self.min_open else '<='} "
        hi = "" if self.max is None else f" {'<' if self.max_open else '<='} {self.max:g}"
        return f"{lo}x{hi}"

    def convert(self, value, param, ctx):
        try:
            v = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(v):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        if self.min is not None and (v < self.min or (self.min_open and v == self.min)) or \
                self.max is not None and (v > self.max or (self.max_open and v == self.max)):
            self.fail(f"{value!r} is not in the range {self._range()}", param, ctx)
        return v


class SizeParam(click.ParamType):
    """``COLSxROWS`` such as ``13x13`` -> (cols, rows), each side in [min_side, max_side] and
    at most max_total in all."""

    name = "COLSxROWS"

    def __init__(self, min_side=1, max_side=MAX_GRID_SIDE, max_total=MAX_GRID_SAMPLES, what="grid"):
        self.min_side, self.max_side, self.max_total, self.what = min_side, max_side, max_total, what

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        m = re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", str(value))
        if not m:
            self.fail(f"{value!r} is not of the form COLSxROWS (e.g. 13x13)", param, ctx)
        c, r = int(m.group(1)), int(m.group(2))
        if not (self.min_side <= c <= self.max_side and self.min_side <= r <= self.max_side):
            self.fail(f"a {self.what} needs {self.min_side} to {self.max_side} per side, got "
                      f"{c}x{r}", param, ctx)
        if c * r > self.max_total:
            self.fail(f"a {self.what} of {c}x{r} = {c * r} is more than {self.max_total}", param, ctx)
        return c, r


class LengthParam(click.ParamType):
    """A length such as ``25mm`` or ``0.025`` -> float (unit suffix kept out of the number)."""

    name = "LENGTH"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?\d+)?)\s*(mm|cm|m)?\s*", str(value))
        v = float(m.group(1)) if m else math.nan
        if not (math.isfinite(v) and 0 < v <= 1e9):
            self.fail(f"{value!r} is not a positive, finite length (e.g. 25mm)", param, ctx)
        return v


class SigmaParam(FiniteFloat):
    """``auto`` or a positive, finite number of pixels (at most 1000)."""

    name = "auto|PIXELS"

    def __init__(self):
        super().__init__(min=0, max=1000, min_open=True)

    def convert(self, value, param, ctx):
        if str(value).lower() == "auto":
            return "auto"
        return super().convert(value, param, ctx)


def check_writable_dir(path, what="output directory") -> None:
    """Fail early (OutputError, exit 2) when ``path`` cannot become a folder: it or its nearest
    existing ancestor is a file, or that ancestor is not writable."""
    from ..errors import OutputError
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise OutputError(f"cannot create {what} {p}: it is a file")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write into {what} {p}: permission denied")
        return
    anc = p.absolute().parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f"cannot create {what} {p}: {anc} is a file")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"cannot create {what} {p}: {anc} is not writable")


def max_pixels_option():
    return click.option("--max-pixels", type=click.IntRange(*MAX_PIXELS_RANGE),
                        default=DEFAULT_MAX_PIXELS, show_default=True,
                        help="Refuse images whose header declares more pixels (before decoding).")


def _input_options():
    """The inputs: the second camera's calibration, the image size limit."""
    return [
        click.option("--calib2", type=click.Path(dir_okay=False), default=None,
                     help="Calibration of the second camera (default: --calib)."),
        max_pixels_option(),
    ]


def _correspondence_options():
    """The correspondence stage (correspondences/): flow, guidance, samples, checks."""
    px = FiniteFloat(min=0, max=1000, min_open=True)
    return [
        click.option("--flow", type=click.Choice(["dis", "farneback"]), default="dis", show_default=True,
                     help="Dense optical flow method."),
        click.option("--preset", type=click.Choice(["ultrafast", "fast", "medium"]), default="medium",
                     show_default=True, help="DIS preset (refused with --flow farneback)."),
        click.option("--grid", type=SizeParam(), default="40x30", show_default=True,
                     help=f"Sample grid; 13x13 reproduces the paper (at most {MAX_GRID_SIDE} per "
                          f"side, {MAX_GRID_SAMPLES} in all)."),
        click.option("--max-side", type=click.IntRange(*MAX_SIDE_RANGE), default=1536,
                     show_default=True,
                     help="Compute the flow with the longest side reduced to this many pixels "
                          "(samples are mapped back to full-size pixels); larger than the image: "
                          "full size."),
        click.option("--guidance", type=click.Choice(["auto", "homography", "interpolated", "none"]),
                     default="auto", show_default=True,
                     help="Pre-align image 2 before the dense flow: by a SIFT + MAGSAC homography, "
                          "by a dense map interpolated from the SIFT matches, auto (the homography, "
                          "and the map too where the flow then follows under 1/4 of the samples); "
                          "none: plain flow."),
        click.option("--sampling", type=click.Choice(["spread", "texture", "grid"]),
                     default="spread", show_default=True,
                     help="Where the grid's budget of samples goes: where the image has texture, "
                          "spread out over the whole image (spread); one per cell at its "
                          "strongest-texture point (texture); cell centres (grid, the paper's)."),
        click.option("--sparse", type=click.Choice(["auto", "always", "never"]), default="auto",
                     show_default=True,
                     help="Add the guidance's SIFT matches, re-tracked by LK, as correspondences: "
                          "where the flow follows under 1/4 of the grid's samples (auto), always, never."),
        click.option("--fb-check", type=click.Choice(["lk", "dense"]), default="lk",
                     show_default=True,
                     help="Forward-backward check: sparse LK back at the samples, or a second "
                          "dense flow field."),
        click.option("--fb-threshold", type=px, default=1.0, show_default=True,
                     help="Forward-backward consistency threshold (px of the flow's resolution, --max-side; "
                          "0 < x <= 1000)."),
    ]


def _estimation_options():
    """Robust rejection, the motion and its errors (estimation.py, motion/)."""
    px = FiniteFloat(min=0, max=1000, min_open=True)
    return [
        click.option("--ransac-threshold", type=px, default=1.0, show_default=True,
                     help="MAGSAC++ inlier threshold (essential matrix, homography; px of the flow's "
                          "resolution, --max-side; 0 < x <= 1000)."),
        click.option("--algorithm", type=click.Choice(["weng", "tsai-huang", "lt"]), default="weng",
                     show_default=True, help="Motion algorithm (error estimates: weng only)."),
        click.option("--rotation-method", type=click.Choice(["w", "e"]), default="w", show_default=True,
                     help="R from (2.18) ||R - W|| (w) or (2.16) (e): the linear estimate's; the "
                          "refinement (default) reports its own R.  Refused for tsai-huang, lt."),
        click.option("--refine/--no-refine", default=True, show_default=True,
                     help="Refine the linear (Sec. II) solution by Levenberg-Marquardt on the Sampson "
                          "distances; errors are then estimated for the refined motion.  "
                          "--no-refine reports the paper's linear algorithm alone."),
        click.option("--loss", type=click.Choice(["squared", "cauchy"]), default="squared",
                     show_default=True,
                     help="Loss of the Sampson refinement: squared, or Cauchy (c = 2, reweighted; "
                          "halves the worst fountain pair's error, slightly worse at 3 views apart); "
                          "refused where nothing is refined (--no-refine, tsai-huang, lt)."),
        click.option("--noise", type=click.Choice(["structure", "isotropic"]), default="structure",
                     show_default=True,
                     help="Noise model: each correspondence's own 2x2 covariance from its "
                          "structure tensors (one sigma per pair), or one isotropic sigma."),
        click.option("--sigma", type=SigmaParam(), default="auto", show_default=True,
                     help="Image noise std in pixels (0 < x <= 1000), or auto (from the residuals)."),
        click.option("--alpha", "alpha_px", type=FiniteFloat(min=0, max=1000), default=1.0,
                     show_default=True, help="Threshold of the T ~ 0 test, in px of the flow's resolution (0 to 1000)."),
        click.option("--correlated-noise/--independent-noise", default=True, show_default=True,
                     help="Widen the noise covariance by the measured spatial correlation of the "
                          "residuals over the grid (reported as correlation_inflation)."),
        click.option("--calib-std", type=StdList(), default=None,
                     help="Standard deviations of the intrinsics (px for fx, fy, cx, cy), for "
                          "calibration files without intrinsics_std: their share is added to the "
                          "estimated errors."),
        click.option("--seed", type=click.IntRange(0, SEED_MAX), default=0, show_default=True,
                     help=f"RANSAC seed (0 to {SEED_MAX})."),
    ]


def _configuration_options():
    """The scene's verdict (configuration.py)."""
    return [
        click.option("--configuration", type=click.Choice(["auto", "general"]), default="auto",
                     show_default=True,
                     help="auto: decide general / planar / pure rotation from the evidence (a "
                          "homography against E); general: the paper's algorithm whatever the scene."),
        click.option("--max-h-ratio", "max_h_inlier_ratio", type=FiniteFloat(0, 1, min_open=True),
                     default=0.94, show_default=True,
                     help="H inliers / E inliers above which the scene is planar or a pure rotation."),
        click.option("--min-parallax", "min_parallax_px", type=FiniteFloat(0), default=1.0,
                     show_default=True,
                     help="Median homography parallax (flow px) below which it is a pure rotation."),
    ]


def _check_and_export_options():
    """The cross-check and the optional exports."""
    return [
        click.option("--crosscheck/--no-crosscheck", default=True, show_default=True,
                     help="Check against pycolmap's relative pose on SIFT matches of its own "
                          "(independent of the flow)."),
        click.option("--colmap", is_flag=True,
                     help="Also write a COLMAP model (two cameras, images, 3-D points and their "
                          "observations; binary and text) to OUT/colmap/sparse/0 for COLMAP, "
                          "OpenMVS or nerfstudio; the images' folder is report colmap.image_path."),
        click.option("--remove-outliers", is_flag=True,
                     help="Drop flyaway points from points.ply and the COLMAP model (Open3D "
                          "statistical outlier removal); the report gives the count."),
        click.option("--normals", is_flag=True,
                     help="Estimate normals (Open3D) and write them to points.ply for shading in "
                          "MeshLab and CloudCompare."),
        click.option("--html/--no-html", default=True, show_default=True,
                     help="Write report.html: the report, the flow overlay and the 3-D points and "
                          "cameras in one self-contained page (batch: the summary as well)."),
    ]


def run_options(f):
    """The options shared by ``run`` and ``batch``, grouped by the step they steer."""
    opts = [*_input_options(), *_correspondence_options(), *_estimation_options(),
            *_configuration_options(), *_check_and_export_options()]
    for o in reversed(opts):
        f = o(f)
    return f


def build_run_options(kw):
    """click kwargs -> RunOptions (consumes the run options from kw)."""
    from ..run_options import RunOptions
    return RunOptions(flow=kw.pop("flow"), preset=kw.pop("preset"), grid=kw.pop("grid"),
                      max_side=kw.pop("max_side"), guidance=kw.pop("guidance"),
                      sampling=kw.pop("sampling"), sparse=kw.pop("sparse"),
                      fb_check=kw.pop("fb_check"),
                      noise=kw.pop("noise"), loss=kw.pop("loss"),
                      fb_threshold_px=kw.pop("fb_threshold"),
                      ransac_threshold_px=kw.pop("ransac_threshold"), algorithm=kw.pop("algorithm"),
                      rotation_method=kw.pop("rotation_method"), sigma=kw.pop("sigma"),
                      alpha_px=kw.pop("alpha_px"), refine=kw.pop("refine"),
                      crosscheck=kw.pop("crosscheck"), seed=kw.pop("seed"),
                      max_pixels=kw.pop("max_pixels"), correlated_noise=kw.pop("correlated_noise"),
                      configuration=kw.pop("configuration"),
                      max_h_inlier_ratio=kw.pop("max_h_inlier_ratio"),
                      min_parallax_px=kw.pop("min_parallax_px"), calib_std=kw.pop("calib_std"),
                      colmap=kw.pop("colmap"), remove_outliers=kw.pop("remove_outliers"),
                      normals=kw.pop("normals"), html=kw.pop("html"))

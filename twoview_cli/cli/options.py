"""Shared option parsing."""

import re

import click


class SizeParam(click.ParamType):
    """``COLSxROWS`` such as ``13x13`` -> (cols, rows)."""

    name = "COLSxROWS"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(value))
        if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
            self.fail(f"{value!r} is not of the form COLSxROWS (e.g. 13x13)", param, ctx)
        return int(m.group(1)), int(m.group(2))


class LengthParam(click.ParamType):
    """A length such as ``25mm`` or ``0.025`` -> float (unit suffix kept out of the number)."""

    name = "LENGTH"

    def convert(self, value, param, ctx):
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?\d+)?)\s*(mm|cm|m)?\s*", str(value))
        if not m or float(m.group(1)) <= 0:
            self.fail(f"{value!r} is not a positive length (e.g. 25mm)", param, ctx)
        return float(m.group(1))


class SigmaParam(click.ParamType):
    """``auto`` or a positive number of pixels."""

    name = "auto|PIXELS"

    def convert(self, value, param, ctx):
        if str(value).lower() == "auto":
            return "auto"
        try:
            v = float(value)
        except ValueError:
            self.fail(f"{value!r} is neither 'auto' nor a number of pixels", param, ctx)
        if not v > 0 or v != v or v == float("inf"):
            self.fail("sigma must be a positive, finite number of pixels", param, ctx)
        return v


def run_options(f):
    """The options shared by ``run`` and ``batch``."""
    opts = [
        click.option("--calib2", type=click.Path(dir_okay=False), default=None,
                     help="Calibration of the second camera (default: --calib)."),
        click.option("--flow", type=click.Choice(["dis", "farneback"]), default="dis", show_default=True,
                     help="Dense optical flow method."),
        click.option("--preset", type=click.Choice(["ultrafast", "fast", "medium"]), default="medium",
                     show_default=True, help="DIS preset."),
        click.option("--grid", type=SizeParam(), default="40x30", show_default=True,
                     help="Sample grid; 13x13 reproduces the paper."),
        click.option("--max-side", type=click.IntRange(min=64), default=None,
                     help="Compute flow with the longest side reduced to this many pixels."),
        click.option("--fb-threshold", type=click.FloatRange(min=0, min_open=True), default=1.0,
                     show_default=True, help="Forward-backward consistency threshold (px)."),
        click.option("--ransac-threshold", type=click.FloatRange(min=0, min_open=True), default=1.0,
                     show_default=True, help="MAGSAC++ and cross-check inlier threshold (px)."),
        click.option("--algorithm", type=click.Choice(["weng", "tsai-huang", "lt"]), default="weng",
                     show_default=True, help="Motion algorithm (error estimates: weng only)."),
        click.option("--rotation-method", type=click.Choice(["w", "e"]), default="w", show_default=True,
                     help="R from (2.18) ||R - W|| (w) or (2.16) (e)."),
        click.option("--sigma", type=SigmaParam(), default="auto", show_default=True,
                     help="Image noise std in pixels, or auto (from the residuals)."),
        click.option("--alpha", "alpha_px", type=click.FloatRange(min=0), default=1.0, show_default=True,
                     help="Threshold of the T ~ 0 test, in pixels."),
        click.option("--refine/--no-refine", default=True, show_default=True,
                     help="Refine the linear (Sec. II) solution by Levenberg-Marquardt on the Sampson "
                          "distances; errors are then estimated for the refined motion.  "
                          "--no-refine reports the paper's linear algorithm alone."),
        click.option("--crosscheck/--no-crosscheck", default=True, show_default=True,
                     help="Compare with pycolmap's relative pose."),
        click.option("--seed", type=int, default=0, show_default=True, help="RANSAC seed."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def build_run_options(kw):
    """click kwargs -> RunOptions (consumes the run options from kw)."""
    from ..run_options import RunOptions
    return RunOptions(flow=kw.pop("flow"), preset=kw.pop("preset"), grid=kw.pop("grid"),
                      max_side=kw.pop("max_side"), fb_threshold_px=kw.pop("fb_threshold"),
                      ransac_threshold_px=kw.pop("ransac_threshold"), algorithm=kw.pop("algorithm"),
                      rotation_method=kw.pop("rotation_method"), sigma=kw.pop("sigma"),
                      alpha_px=kw.pop("alpha_px"), refine=kw.pop("refine"), crosscheck=kw.pop("crosscheck"), seed=kw.pop("seed"))

"""``twoview calib IMAGES... [--board 6x9 | --charuco 7x5 --marker M --dictionary NAME]
[--model pinhole|fisheye] -o calib/NAME.yaml``."""

from pathlib import Path

import click

from .options import LengthParam, SizeParam, check_writable_dir, max_pixels_option

SUFFIXES = (".yaml", ".yml", ".xml", ".json")


def _output(ctx, param, value):
    if Path(value).suffix.lower() not in SUFFIXES:
        raise click.BadParameter(f"{value!r} must end in {', '.join(SUFFIXES)} (OpenCV YAML or "
                                 "XML, or JSON)", ctx, param)
    return value


@click.command()
@click.argument("images", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--board", type=SizeParam(min_side=3, max_side=1000, max_total=250_000,
                                        what="chessboard (inner corners)"),
              default="6x9", show_default=True,
              help="Inner corners of the chessboard, COLSxROWS (OpenCV needs at least 3x3).")
@click.option("--charuco", type=SizeParam(min_side=2, max_side=1000, max_total=250_000,
                                          what="ChArUco board (squares)"), default=None,
              help="Calibrate from a ChArUco board of SQUARESxSQUARES squares (cols x rows) "
                   "instead of a chessboard; views showing part of the board count.")
@click.option("--square", type=LengthParam(), default="1", show_default=True,
              help="Square side (e.g. 25mm); sets the unit of the board poses only.")
@click.option("--marker", type=LengthParam(), default=None,
              help="ChArUco marker side, in the unit of --square (default 0.75 x --square).")
@click.option("--dictionary", default="DICT_4X4_50", show_default=True,
              help="ChArUco markers' ArUco dictionary, as OpenCV names it.")
@click.option("--legacy-pattern", is_flag=True,
              help="ChArUco board made by OpenCV before 4.6 or calib.io (even row counts).")
@click.option("--model", type=click.Choice(["pinhole", "fisheye"]), default="pinhole",
              show_default=True,
              help="Lens model: pinhole with OpenCV's 5 distortion coefficients, or fisheye "
                   "(cv2.fisheye, k1..k4); recorded as camera_model in the file.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), callback=_output,
              help="Calibration file to write: OpenCV FileStorage YAML (.yaml, .yml), XML (.xml) "
                   "or JSON (.json), all readable by `twoview run --calib`.")
@click.option("--debug-dir", "--debug", "debug_dir", type=click.Path(file_okay=False), default=None,
              help="Write images with the detected corners here.")
@max_pixels_option()
@click.pass_context
def calib(ctx, images, board, charuco, square, marker, dictionary, legacy_pattern, model, output,
          debug_dir, max_pixels):
    """Calibrate a camera from chessboard or ChArUco images (cv2.calibrateCameraExtended, or
    cv2.fisheye.calibrate for --model fisheye)."""
    from ..calibration.files import write_calibration

    check_writable_dir(Path(output).parent, "folder")
    if debug_dir is not None:
        check_writable_dir(debug_dir, "debug folder")
    given = {p for p in ("board", "marker", "dictionary", "legacy_pattern")
             if ctx.get_parameter_source(p) == click.core.ParameterSource.COMMANDLINE}
    if charuco is not None and "board" in given:
        raise click.UsageError("--board is the chessboard's and --charuco the ChArUco board's; "
                               "give one of them")
    stray = sorted(given - {"board"})
    if charuco is None and stray:
        raise click.UsageError(f"--{stray[0].replace('_', '-')} describes a ChArUco board; "
                               "give --charuco too")
    if charuco is None:
        from ..calibration.chessboard import calibrate_chessboard
        r = calibrate_chessboard(images, board, square, debug_dir, max_pixels, model)
    else:
        from ..calibration.charuco import calibrate_charuco
        marker = 0.75 * square if marker is None else marker
        if not marker < square:
            raise click.BadParameter(f"the marker ({marker:g}) must be smaller than the square "
                                     f"({square:g}), in the same unit", param_hint="--marker")
        r = calibrate_charuco(images, charuco, square, marker, dictionary, debug_dir, max_pixels,
                              model, legacy_pattern)
    for p in r.skipped:
        click.echo(f"skipped (board not found): {p}", err=True)
    click.echo(f"camera model        {r.calibration.model}")
    click.echo(f"views used          {len(r.per_view_errors)} of {len(images)}")
    click.echo(f"RMS reprojection    {r.rms_px:.4f} px")
    for p, e in r.per_view_errors.items():
        click.echo(f"  {e:.4f} px  {p}")
    K, s = r.calibration.K, r.std_intrinsics
    click.echo(f"fx = {K[0, 0]:.3f} +- {s['fx']:.3f}   fy = {K[1, 1]:.3f} +- {s['fy']:.3f}")
    click.echo(f"cx = {K[0, 2]:.3f} +- {s['cx']:.3f}   cy = {K[1, 2]:.3f} +- {s['cy']:.3f}")
    click.echo("distortion          " + "  ".join(f"{v:.5f}" for v in r.calibration.dist))
    write_calibration(output, r.calibration)
    click.echo(f"wrote {output}")

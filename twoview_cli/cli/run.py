"""``twoview run IMG1 IMG2 --calib FILE``."""

import logging

import click

from .combinations import check_combinations
from .options import build_run_options, check_writable_dir, run_options

log = logging.getLogger("twoview")

EXIT_DEGENERATE = 3     # as EstimationError's: the estimate exists but is not meaningful


@click.command()
@click.argument("image1", type=click.Path(dir_okay=False))
@click.argument("image2", type=click.Path(dir_okay=False))
@click.option("--calib", required=True, type=click.Path(dir_okay=False),
              help="Calibration (OpenCV YAML/XML or JSON) of the first camera.")
@run_options
@click.option("-o", "--out", type=click.Path(file_okay=False), default=None,
              help="Output folder (default: IMG1STEM__IMG2STEM).")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON report on stdout.")
@click.pass_context
def run(ctx, image1, image2, calib, out, as_json, **kw):
    """Motion, structure and estimated errors between two images.

    Writes report.json, points.ply (camera-1 coordinates, baseline = 1; the last two vertices
    are the camera centres, red = camera 1, green = camera 2), flow.png and report.html (all of
    it in one page that opens offline; --no-html skips it).  Exit code 3 when
    the images do not overlap (nothing written), or the result is degenerate or weakly
    supported: near planar, a focal length the homography contradicts, points behind a camera
    (the report is still written).  report.json's options_used says what took effect.
    """
    from ..calibration import read_calibration
    from ..outputs import default_out_dir, write_outputs
    from ..pipeline import run_pair
    from ..report import build_report, format_text, to_json

    calib2 = kw.pop("calib2")
    for w in check_combinations(ctx):
        log.warning(w)
    options = build_run_options(kw)
    cal1 = read_calibration(calib)
    cal2 = read_calibration(calib2) if calib2 else None
    shown = set()
    for w in (*cal1.warnings, *(cal2.warnings if cal2 else ())):
        if w not in shown:
            log.warning(w)
            shown.add(w)
    out = out or default_out_dir(image1, image2)
    check_writable_dir(out)
    result = run_pair(image1, image2, cal1, cal2, options, progress=lambda s: log.info("%s ...", s))
    report = build_report(result)
    write_outputs(result, out, report)
    click.echo(to_json(report) if as_json else format_text(report), nl=not as_json)
    if as_json:                    # the text report lists them already: say each warning once
        for w in result.warnings:
            if w not in shown:
                log.warning(w)
    if result.degenerate:
        ctx.exit(EXIT_DEGENERATE)

"""``twoview`` command group: verbosity, --debug, and the mapping of errors to exit codes.

Exit codes: 0 success; 2 usage or input error (bad option, missing/corrupt image, malformed
calibration, unwritable output); 3 estimation impossible or degenerate (the report is still
written when there is one); 4 (batch) some pairs failed.
"""

import logging
import sys

import click

from .. import __version__

EXIT_DEGENERATE = 3


class TwoviewGroup(click.Group):
    """Runs subcommands, turning TwoviewError into one line on stderr and its exit code."""

    def invoke(self, ctx):
        from ..errors import TwoviewError
        try:
            return super().invoke(ctx)
        except TwoviewError as e:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"twoview: error: {e}", err=True)
            ctx.exit(e.exit_code)


@click.group(cls=TwoviewGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="twoview")
@click.option("-v", "--verbose", count=True, help="More log output on stderr.")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx, verbose, debug):
    """Motion and structure from two views with error estimation (Weng, Huang & Ahuja 1989).

    Convention: x2 = R x1 + T maps camera-1 to camera-2 coordinates.
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    logging.basicConfig(level=logging.WARNING - 10 * verbose, stream=sys.stderr,
                        format="twoview: %(message)s")


def _register():
    from .batch import batch
    from .calib import calib
    from .run import run
    from .simulate import simulate
    cli.add_command(run)
    cli.add_command(calib)
    cli.add_command(simulate)
    cli.add_command(batch)


_register()


def main():
    cli(prog_name="twoview")

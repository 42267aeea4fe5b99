"""``twoview`` command group: verbosity, --debug, and the mapping of errors to exit codes.

Every error is one line on stderr, ``twoview: error: ...`` (usage errors too, with a pointer
to ``--help``); ``--debug`` shows the traceback of library errors instead.  Exit codes: 0
success; 1 internal error (a bug: rerun with --debug and report it); 2 usage or input error
(bad option, missing/corrupt image, malformed calibration, unwritable output); 3 estimation
impossible or degenerate (the report is still written when there is one); 4 (batch) some
pairs failed; 130 interrupted (Ctrl-C); 141 the output pipe closed early (``| head``).
"""

import logging
import os
import signal
import sys
import threading

import click

from .. import __version__

EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141          # 128 + SIGPIPE, as the shell reports a reader that left
_CV_LOG_LEVELS = ("SILENT", "WARNING", "INFO", "DEBUG")     # OPENCV_LOG_LEVEL per -v


_sigint = threading.Event()     # a Ctrl-C arrived: whatever error follows, exit 130


def _on_sigint(signum, frame):
    _sigint.set()
    raise KeyboardInterrupt


def _exit_interrupted(signum=None, frame=None):
    """After the command: a Ctrl-C during interpreter shutdown still exits 130."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    os._exit(EXIT_INTERRUPTED)


def one_line(text) -> str:
    """Collapse a message onto one line."""
    return " ".join(str(text).split())


def _error(message):
    click.echo(f"twoview: error: {one_line(message)}", err=True)


def _interrupted():
    click.echo("\ntwoview: interrupted", err=True)


class TwoviewGroup(click.Group):
    """Runs subcommands, turning every error into one line on stderr and its exit code."""

    def invoke(self, ctx):
        from ..errors import TwoviewError

        def debug():       # set by the group's callback, which runs inside super().invoke
            return bool(ctx.obj and ctx.obj.get("debug"))
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except KeyboardInterrupt:
            _interrupted()
            ctx.exit(EXIT_INTERRUPTED)
        except BrokenPipeError:         # stdout closed early (`| head`): not an error of ours
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            ctx.exit(EXIT_BROKEN_PIPE)
        except Exception as e:
            if _sigint.is_set():        # e.g. an import cut short by Ctrl-C: ImportError
                _interrupted()
                ctx.exit(EXIT_INTERRUPTED)
            if not isinstance(e, TwoviewError):
                if debug():
                    raise
                _error(f"internal error: {type(e).__name__}: {e} (rerun with --debug for the "
                       "traceback, and please report it)")
                ctx.exit(EXIT_INTERNAL)
            if debug():
                raise
            _error(e)
            ctx.exit(e.exit_code)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        """click's main, with usage errors as one line (``twoview: error: ...``) and Ctrl-C as
        exit code 130 wherever it lands."""
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        _sigint.clear()
        ours = (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler)
        if ours:
            signal.signal(signal.SIGINT, _on_sigint)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click.exceptions.NoArgsIsHelpError as e:     # bare `twoview`: the help
            click.echo(e.format_message(), err=True)
            sys.exit(e.exit_code)
        except click.ClickException as e:
            hint = ""
            if isinstance(e, click.UsageError) and e.ctx is not None:
                hint = f" (see '{e.ctx.command_path} --help')"
            _error(e.format_message() + hint)
            sys.exit(e.exit_code)
        except (click.Abort, KeyboardInterrupt):
            _interrupted()
            sys.exit(EXIT_INTERRUPTED)
        finally:
            if ours:
                signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.exit(rv if isinstance(rv, int) and not isinstance(rv, bool) else 0)


class _EchoHandler(logging.Handler):
    """Log records as ``twoview: message`` (``twoview: warning: ...`` from WARNING up) on the
    current stderr."""

    def emit(self, record):
        try:
            msg = one_line(record.getMessage())
            level = "" if record.levelno < logging.WARNING else f"{record.levelname.lower()}: "
            click.echo(f"twoview: {level}{msg}", err=True)
        except Exception:
            self.handleError(record)


def configure_logging(verbose: int) -> None:
    """Logging on stderr (WARNING, -v INFO, -vv DEBUG) and OpenCV's own log to match
    (silent by default: its messages duplicate ours)."""
    root = logging.getLogger()
    for h in [h for h in root.handlers if isinstance(h, _EchoHandler)]:
        root.removeHandler(h)
    root.addHandler(_EchoHandler())
    root.setLevel(max(logging.DEBUG, logging.WARNING - 10 * verbose))
    level = _CV_LOG_LEVELS[min(verbose, len(_CV_LOG_LEVELS) - 1)]
    os.environ["OPENCV_LOG_LEVEL"] = level
    if "cv2" in sys.modules:
        cv_logging = getattr(getattr(sys.modules["cv2"], "utils", None), "logging", None)
        if cv_logging is not None:
            cv_logging.setLogLevel(getattr(cv_logging, f"LOG_LEVEL_{level}"))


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
    configure_logging(verbose)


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
    """The ``twoview`` console script."""
    try:
        cli(prog_name="twoview")
    finally:
        signal.signal(signal.SIGINT, _exit_interrupted)
        if _sigint.is_set():     # skip a shutdown that an interrupted import may have broken
            _exit_interrupted()


if __name__ == "__main__":      # python -m twoview_cli.cli.main
    main()

"""``twoview simulate EXPERIMENT`` (thin: the work is in twoview_cli.simulate)."""

import re

import click

#: Named options -> experiment parameter names (see each experiment's module docstring).
NAMED = {"points": "n_points", "resolution": "resolution", "axis": "axis", "angle": "angle_deg",
         "translation": "T", "object_size": "object_size", "object_distance": "object_distance",
         "image_size": "image_size", "rounding": "rounding"}


class _Progress:
    """Feeds the library's progress callback into a click progress bar on stderr."""

    def __init__(self, quiet):
        self.quiet, self.bar = quiet, None

    def start(self, total):
        if not self.quiet:
            self.bar = click.progressbar(length=total, label="simulating", file=click.get_text_stream("stderr"),
                                         show_eta=True, show_percent=True)
            self.bar.__enter__()

    def __call__(self, n):
        if self.bar is not None:
            self.bar.update(n)

    def close(self):
        if self.bar is not None:
            self.bar.__exit__(None, None, None)


def _setting(value):
    out = {}
    for item in value:
        m = re.fullmatch(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=(.*)", item)
        if not m:
            raise click.BadParameter(f"{item!r} is not KEY=VALUE", param_hint="--set")
        out[m.group(1)] = m.group(2).strip()
    return out


@click.command()
@click.argument("experiment", required=False)
@click.option("--trials", type=click.IntRange(min=1), default=None,
              help="Trials per sweep point (default: the paper's count for each experiment).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Master seed (a non-negative integer).")
@click.option("-o", "--out", type=click.Path(file_okay=False), default="out/simulate", show_default=True,
              help="Output folder for <experiment>.csv/.png/.txt.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes (results do not depend on it).")
@click.option("--points", type=str, default=None,
              help="Number of points (n_points), or a list such as 8:20 for fig8/fig9.")
@click.option("--resolution", type=click.IntRange(min=2), default=None, help="Pixels per image side.")
@click.option("--axis", type=str, default=None, help="Rotation axis X,Y,Z.")
@click.option("--angle", type=float, default=None, help="Rotation angle, degrees (angle_deg).")
@click.option("--translation", type=str, default=None, help="Translation X,Y,Z (T).")
@click.option("--object-size", type=float, default=None, help="Side of the cube of points.")
@click.option("--object-distance", type=float, default=None, help="Distance of the cube's centre.")
@click.option("--image-size", type=float, default=None, help="Side of the square image (focal units).")
@click.option("--rounding/--no-rounding", default=None, help="Round image coordinates to pixels.")
@click.option("-s", "--set", "settings", multiple=True, metavar="KEY=VALUE",
              help="Override any parameter (repeatable), e.g. t_norms=0.5:4.5:20, axes='1,0,0;0,1,0'.")
@click.option("--list", "list_params", is_flag=True,
              help="List the experiments (with EXPERIMENT: its parameters) and exit.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def simulate(experiment, trials, seed, out, jobs, settings, list_params, quiet, **named):
    """Reproduce the simulations of Weng-Huang-Ahuja 1989 and Tsai-Huang 1984.

    EXPERIMENT: fig6 ... fig16, tsai-huang-tables, crb, or all (``--list`` lists them).
    Writes EXPERIMENT.csv (every plotted value), EXPERIMENT.png and EXPERIMENT.txt (the
    verdict, also printed) into --out.  Exit code 2 for an unknown experiment or an invalid
    parameter.
    """
    from .. import simulate as sim

    overrides = {NAMED[k]: v for k, v in named.items() if v is not None}
    overrides.update(_setting(settings))
    if list_params and experiment is None:
        for n, e in sim.EXPERIMENTS.items():
            click.echo(f"{n}: {e.figure}")
        return
    if experiment is None:
        raise click.UsageError("missing argument EXPERIMENT (one of: all, "
                               f"{', '.join(sim.EXPERIMENTS)}; --list lists them)")
    if list_params:
        names = sim.experiment_names(experiment)
        params = sim.resolve_all(names, overrides, trials)
        for n in names:
            click.echo(f"{n}:")
            for k, v in params[n].items():
                click.echo(f"  {k} = {sim.format_param(v)}")
        return
    progress = _Progress(quiet)
    try:
        results = sim.run(experiment, overrides, trials=trials, seed=seed, jobs=jobs, progress=progress)
    finally:
        progress.close()
    for r in results:
        sim.write_outputs(sim.EXPERIMENTS[r.name], r, out)
        click.echo(f"{r.name}: {r.verdict}")

"""Options that cannot apply together: refused when the user gave them on the command line
(click.UsageError: exit 2, one line), before any work starts; what took effect otherwise is
recorded in report.json's options_used (options_used.py)."""

import click


def check_combinations(ctx: click.Context) -> list[str]:
    """Refuse (click.UsageError: exit 2, one line) an option given on the command line that
    cannot apply with the others: --preset with --flow farneback (DIS only); --refine, --loss
    or --rotation-method with --algorithm tsai-huang or lt (not refined; their own rotation);
    --loss with --no-refine.  An option left at its default is recorded in report.json's
    options_used instead (options_used.py).  -> the warnings to show (rotation_method_note)."""
    from ..motion import ESTIMATORS
    given = {k for k in ctx.params
             if ctx.get_parameter_source(k) == click.core.ParameterSource.COMMANDLINE}
    p = ctx.params

    def refuse(opt, why):
        raise click.UsageError(f"{opt} {why}", ctx)
    if "preset" in given and p["flow"] != "dis":
        refuse("--preset", f"sets DIS's preset and has no effect with --flow {p['flow']}")
    estimator = ESTIMATORS[p["algorithm"]]
    if not estimator.refinable:
        if "refine" in given and p["refine"]:
            refuse("--refine", f"has no effect with --algorithm {p['algorithm']} (not refined)")
        if "loss" in given:
            refuse("--loss", f"has no effect with --algorithm {p['algorithm']} (not refined)")
    if estimator.rotation is not None and "rotation_method" in given:
        refuse("--rotation-method", f"has no effect with --algorithm {p['algorithm']} (its R "
               f"is the {estimator.rotation})")
    if "loss" in given and not p["refine"]:
        refuse("--loss", "is the refinement's loss and has no effect with --no-refine")
    note = rotation_method_note(ctx)
    return [note] if note else []


def rotation_method_note(ctx: click.Context) -> str | None:
    """The warning for an explicit --rotation-method under the refinement (it shapes only the
    linear estimate; the reported R is the refinement's), or None."""
    from ..motion import ESTIMATORS
    p, estimator = ctx.params, ESTIMATORS[ctx.params["algorithm"]]
    if (ctx.get_parameter_source("rotation_method") == click.core.ParameterSource.COMMANDLINE
            and p["refine"] and estimator.refinable):
        return ("--rotation-method shapes only the linear (Sec. II) estimate; the reported R is "
                "the Sampson refinement's (use --no-refine for the linear one)")
    return None

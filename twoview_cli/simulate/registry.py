"""The registered experiments, by CLI name, and the parameters of a set of them."""

from ..errors import InputError
from . import crb, fig6, fig7_8, fig9, fig10, fig11_15, fig12, fig13_14, fig16, tsai_huang
from .experiment import Experiment
from .params import resolve_params

#: Every experiment by name, in the order ``all`` runs and lists them.
EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    fig6.EXPERIMENT, fig7_8.FIG7, fig7_8.FIG8, fig9.EXPERIMENT, fig10.EXPERIMENT, fig11_15.FIG11,
    fig12.EXPERIMENT, fig13_14.FIG13, fig13_14.FIG14, fig11_15.FIG15, fig16.EXPERIMENT,
    tsai_huang.EXPERIMENT, crb.EXPERIMENT)}


def experiment_names(name: str) -> list[str]:
    """["fig6", ...] for a name or "all"; InputError for an unknown one."""
    if name == "all":
        return list(EXPERIMENTS)
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment {name!r}; choose one of: all, {', '.join(EXPERIMENTS)}")
    return [name]


def resolve_all(names: list[str], overrides: dict | None = None, trials: int | None = None) -> dict[str, dict]:
    """{name: params}: the overrides applied to every named experiment that has the parameter
    (all of them must for a single experiment); InputError if a key fits none."""
    overrides = dict(overrides or {})
    if trials is not None:
        overrides["trials"] = trials
    out = {}
    for n in names:
        e = EXPERIMENTS[n]
        mine = {k: v for k, v in overrides.items() if k in e.defaults or len(names) == 1}
        out[n] = resolve_params(e, mine)
    unused = [k for k in overrides if not any(k in EXPERIMENTS[n].defaults for n in names)]
    if unused:
        raise InputError(f"no experiment among {', '.join(names)} has parameter(s) {', '.join(unused)}")
    return out

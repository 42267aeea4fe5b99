"""Small matplotlib helpers (Agg, imported on use) so every figure looks alike: modest size,
one panel per sub-figure of the paper, (a), (b), (c) titles, legend in every panel."""

from collections.abc import Callable, Sequence
from typing import Any

#: Line styles of the paper's figures: solid for errors, long / short dashes for Fig. 8.
STYLES = {"R": "-", "T": "--", "depth": ":", "E": "-."}


def panels(n: int, titles: Sequence[str], xlabel: str, ylabel: str, suptitle: str, width: float = 3.6,
           height: float = 3.0, logy: bool = False) -> tuple[Any, list]:
    """A figure with ``n`` side-by-side panels titled ``titles``; -> (fig, axes list)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, n, figsize=(width * n + 0.4, height + 0.5), squeeze=False)
    axes = list(axes[0])
    for ax, t in zip(axes, titles):
        ax.set_title(t, fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if logy:
            ax.set_yscale("log")
    fig.suptitle(suptitle, fontsize=9)
    return fig, axes


def finalize(fig: Any, axes: Sequence) -> Any:
    """Legends in every panel that has labelled lines, and a tight layout.  -> fig.

    tight_layout leaves a placeholder layout engine on the figure, and savefig then lays the
    whole figure out once more (a draw without rendering, for a layout that no longer
    changes: a third of simulate's drawing time); without an engine the PNG is the same."""
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.set_layout_engine(None)
    return fig


def sweep_panels(result: Any, x: str, xlabel: str, suptitle: str, title: Callable[[Callable, str], str],
                 ms: float = 2.5, ref: bool = False) -> Any:
    """One panel per value of the ``panel`` column, each plotting the mean R, T-hat and depth
    errors (sweeps.SWEEP_ERRORS) against column ``x``.

    title(first, p) -> the panel's title, where ``first(column)`` is that column's first value
    in panel p.  ref: also draw the ``<column>_ref`` curves faintly (Fig. 15 over Fig. 11).
    """
    from .sweeps import SWEEP_ERRORS
    panel_ids = sorted(set(result.column("panel")))

    def where(p):
        return lambda r: r["panel"] == p

    titles = [title(lambda c, p=p: result.column(c, where(p))[0], p) for p in panel_ids]
    fig, axes = panels(len(panel_ids), titles, xlabel, "relative error", suptitle, logy=True)
    for a, p in zip(axes, panel_ids):
        xs = result.column(x, where(p))
        for c, lab in zip(SWEEP_ERRORS, ("R", "T", "relative depths")):
            st = STYLES[c.split("_")[0]]
            line, = a.plot(xs, result.column(c, where(p)), st, marker="o", ms=ms, label=lab)
            if ref:
                a.plot(xs, result.column(c + "_ref", where(p)), st, color=line.get_color(),
                       alpha=0.35, lw=1, label=f"{lab}, Fig. 11 set-up")
    return finalize(fig, axes)


def vector_text(first: Callable[[str], float], prefix: str) -> str:
    """'(x, y, z)' of the columns prefix_x, prefix_y, prefix_z."""
    return "(" + ", ".join(f"{first(f'{prefix}_{c}'):g}" for c in "xyz") + ")"

"""summary.png: one column per pair, three panels (rotation angle; estimated and actual errors
of R and T-hat; image error); failed pairs shaded red, degenerate ones orange."""

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .record import PairSummary

if TYPE_CHECKING:  # matplotlib is imported where it is used
    from matplotlib.figure import Figure

#: Most pair labels written on the x axis; beyond it every k-th pair is labelled.
MAX_LABELS = 60
STATUS_COLOURS = {"failed": "tab:red", "degenerate": "tab:orange"}
#: Marker of the rotation angle per scene configuration (configuration.py).
CONFIGURATION_MARKERS = {"general": "o", "planar": "s", "pure_rotation": "^", "near_planar": "D",
                         "degenerate": "X"}


def _values(summaries: Sequence[PairSummary], key: str) -> np.ndarray:
    return np.array([np.nan if getattr(s, key) is None else float(getattr(s, key))
                     for s in summaries])


def pair_labels(summaries: Sequence[PairSummary]) -> list[str]:
    """'stem1-stem2' per pair (the folder is written above the panels)."""
    def stem(name):
        return name.rsplit(".", 1)[0]
    return [f"{stem(s.image1)}-{stem(s.image2)}" for s in summaries]


def folder_groups(summaries: Sequence[PairSummary]) -> list[tuple[str, int, int]]:
    """(folder, first index, last index) of each run of consecutive pairs of one folder."""
    groups = []
    for i, s in enumerate(summaries):
        if groups and groups[-1][0] == s.folder:
            groups[-1] = (s.folder, groups[-1][1], i)
        else:
            groups.append((s.folder, i, i))
    return groups


def summary_png(summaries: Sequence[PairSummary], closure: dict | None = None,
                dpi: int = 100) -> bytes:
    """summary.png's bytes (summary_figure drawn by Agg)."""
    buf = io.BytesIO()
    summary_figure(summaries, closure).savefig(buf, dpi=dpi, format="png")
    return buf.getvalue()


def summary_figure(summaries: Sequence[PairSummary], closure: dict | None = None) -> "Figure":
    """The summary figure (a matplotlib Figure on an Agg canvas; no pyplot state): per pair a
    column of markers (no joining lines: pairs are not a series), the legend right of the
    panels, pair labels under the last panel, each failed / degenerate pair's column shaded;
    with closure stats (batch.closure.closure_stats), their calibration plot on the right."""
    n = len(summaries)
    width = min(24.0, max(7.0, 0.3 * n + 4.0))
    fig, ax = _figure(width, closure)
    _plot_pairs(ax, summaries)
    shaded = _shade_pairs(ax, summaries)
    _legend(ax, shaded)
    _pair_ticks(ax[2], summaries, width)
    return fig


def _figure(width, closure):
    """The Figure and its three panels, sharing x; with closure's calibration curve, that plot
    in a subfigure on the right.  -> (fig, ax (3,))."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    curve = closure is not None and "calibration_curve" in closure
    fig = Figure(figsize=(width + (5.0 if curve else 0.0), 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    panels = fig
    if curve:
        from .closure import draw_calibration
        panels, right = fig.subfigures(1, 2, width_ratios=[width, 5.0])
        draw_calibration(right.subplots(1, 1), closure)
    return fig, panels.subplots(3, 1, sharex=True)


def _plot_pairs(ax, summaries):
    """The markers: rotation angle by configuration; estimated (and actual) errors of R and
    T-hat, log scale when any is finite; image error."""
    x = np.arange(len(summaries))
    marker = {"ls": "none", "ms": 6}
    angle = _values(summaries, "rotation_angle_deg")
    for conf, style in CONFIGURATION_MARKERS.items():
        pick = np.array([(s.configuration or "general") == conf for s in summaries])
        if pick.any():
            ax[0].plot(x[pick], angle[pick], style, color="C0", **marker,
                       label=f"rotation angle ({conf.replace('_', ' ')} scene)")
    ax[0].set_ylabel("rotation angle (deg)")
    ax[1].plot(x, _values(summaries, "rotation_std_deg"), "o", color="C1", **marker,
               label="R estimated std")
    ax[1].plot(x, _values(summaries, "translation_std_deg"), "s", color="C2", **marker,
               label="T̂ estimated std")
    if any(s.rotation_error_deg is not None for s in summaries):
        ax[1].plot(x, _values(summaries, "rotation_error_deg"), "x", color="C1", mew=2, **marker,
                   label="R actual error")
        ax[1].plot(x, _values(summaries, "translation_error_deg"), "+", color="C2", mew=2,
                   **marker, label="T̂ actual error")
    if np.any(np.isfinite(np.r_[_values(summaries, "rotation_std_deg"),
                                _values(summaries, "translation_std_deg")])):
        ax[1].set_yscale("log")
    ax[1].set_ylabel("error (deg)")
    ax[2].plot(x, _values(summaries, "image_error_px"), "o", color="C3", **marker,
               label="image error")
    ax[2].set_ylabel("image error (px)")


def _shade_pairs(ax, summaries) -> set:
    """Each failed / degenerate pair's column shaded, a dashed line between folders, the
    folder names on top.  -> the statuses shaded."""
    n = len(summaries)
    shaded = set()
    for i, s in enumerate(summaries):
        if s.status in STATUS_COLOURS:
            shaded.add(s.status)
            for a in ax:
                a.axvspan(i - 0.5, i + 0.5, color=STATUS_COLOURS[s.status], alpha=0.25, lw=0)
    groups = folder_groups(summaries)
    for a in ax:
        a.set_xlim(-0.5, n - 0.5)        # every pair's column full width, the last one too
        a.grid(True, axis="y", alpha=0.3)
        for _, first, _ in groups[1:]:
            a.axvline(first - 0.5, color="0.4", lw=1, ls="--")
    top = ax[0].secondary_xaxis("top")
    top.set_xticks([(a + b) / 2 for _, a, b in groups], [g[0] for g in groups], fontsize=9)
    top.tick_params(length=0)
    return shaded


def _legend(ax, shaded):
    """One legend right of the panels: the first two panels' markers and the shaded statuses."""
    from matplotlib.patches import Patch

    h0, l0 = ax[0].get_legend_handles_labels()
    handles, labels = ax[1].get_legend_handles_labels()
    handles, labels = h0 + handles, l0 + labels
    handles += [Patch(color=STATUS_COLOURS[k], alpha=0.25) for k in sorted(shaded)]
    labels += [f"{k} pair" for k in sorted(shaded)]
    ax[1].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9,
                 frameon=False)


def _pair_ticks(ax, summaries, width):
    """Pair labels under the last panel: at most MAX_LABELS, horizontal when they fit (9 pt:
    ~0.075 in a character), else at 45 degrees."""
    n = len(summaries)
    step = max(1, int(np.ceil(n / MAX_LABELS)))
    ticks = np.arange(n)[::step]
    names = pair_labels(summaries)
    room = (width - 3.0) / max(1, len(ticks))
    flat = max(len(names[i]) for i in ticks) * 0.075 < 0.9 * room
    ax.set_xticks(ticks, [names[i] for i in ticks], rotation=0 if flat else 45,
                  ha="center" if flat else "right", rotation_mode="anchor", fontsize=9)
    ax.set_xlabel("pair" + (f" (one in {step} labelled)" if step > 1 else ""))

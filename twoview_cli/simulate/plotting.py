"""Small matplotlib helpers (Agg, imported on use) so every figure looks alike: modest size,
one panel per sub-figure of the paper, (a), (b), (c) titles, legend in every panel."""

#: Line styles of the paper's figures: solid for errors, long / short dashes for Fig. 8.
STYLES = {"R": "-", "T": "--", "depth": ":", "E": "-."}


def panels(n, titles, xlabel, ylabel, suptitle, width=3.6, height=3.0, logy=False):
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


def finish(fig, axes):
    """Legends and layout."""
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig

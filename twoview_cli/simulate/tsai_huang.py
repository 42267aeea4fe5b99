"""Tables I-IV of Tsai & Huang (1984), Sec. V: errors vs perturbation of (X', Y') and vs the
number of points, motions A (large) and B (small).

Set-up.  Motion A: theta = 78 deg about the axis of direction cosines (cos 52, cos 75, cos 42)
deg, ``dx/dz = 23, dy/dz = -10``; motion B: theta = 1 deg about the same axis, ``dx/dz = dy/dz
= -0.1``.  The 1984 paper gives neither the point distribution nor |T|; we take dz = 1
(``delta_z``) and points uniform in a cube of side 30 centred at depth 20 (its Test 1 depths
run 4-36), with no field-of-view limit (``image_size = inf``) and no rounding.  "Perturbation
of p percent" of (X', Y') is read as ``X' (1 + p/100 u)``, ``Y' (1 + p/100 u')`` with u, u'
independent uniform in [-1, 1].  The paper reports one test per cell; we report the median
over ``trials`` trials (the 8-point cells are heavy-tailed).

Errors (fractions, not percent): E with e9 = 1 (their normalisation (36)):
``||E/e9 - E0/e9_0|| / ||E0/e9_0||``; R: ``||R - R0|| / ||R0||``; translation ratios:
``||(dx/dz, dy/dz) - (dx0/dz0, dy0/dz0)|| / ||(dx0/dz0, dy0/dz0)||``; ``eps_cond_H``: the
perturbation fraction times the condition number of the n x 8 matrix of (36).  For the
Tsai-Huang rows the ratios come from Theorem I's ratio formula applied to their E.

CSV columns: ``table, motion, n_points, perturbation_pct, algorithm, E_error, R_error,
T_ratio_error, eps_cond_H, paper_E_error, paper_R_error, paper_T_ratio_error,
paper_eps_cond_H`` (paper_* only on the tsai-huang rows, NaN elsewhere).
"""

from typing import TYPE_CHECKING

import numpy as np

from . import plotting
from .experiment import Experiment, ExperimentResult, Finding, Unit, columns_of, verdict_head
from .trials import TSAI_HUANG_ALGS as ALGS
from .trials import perturbed_trials

if TYPE_CHECKING:
    from matplotlib.figure import Figure

COLUMNS = ("table", "motion", "n_points", "perturbation_pct", "algorithm", "E_error", "R_error",
           "T_ratio_error", "eps_cond_H", "paper_E_error", "paper_R_error", "paper_T_ratio_error",
           "paper_eps_cond_H")
ERRORS = ("E_error", "R_error", "T_ratio_error", "eps_cond_H")

DEFAULTS = dict(trials=100, motion_a_angle_deg=78.0, motion_a_direction_angles=(52.0, 75.0, 42.0),
                motion_a_ratios=(23.0, -10.0), motion_b_angle_deg=1.0,
                motion_b_direction_angles=(52.0, 75.0, 42.0), motion_b_ratios=(-0.1, -0.1),
                delta_z=1.0, object_size=30.0, object_distance=20.0, n_points=8,
                perturbations_pct=[0.0, 0.1, 0.5, 1.0, 2.0], table2_perturbation_pct=1.0,
                n_points_table2=[8, 9, 20], table3_perturbation_pct=3.0, n_points_table3=[8, 20],
                table4_perturbation_pct=2.0, n_points_table4=20)

#: The paper's numbers (fractions): (E, R, T ratios, eps cond H) per (table, motion, n, pct).
PAPER = {
    ("I", "A", 8, 0.0): (0.0, 0.0, 0.0, None), ("I", "A", 8, 0.1): (0.0730, 0.0136, 0.0051, None),
    ("I", "A", 8, 0.5): (0.2936, 0.0696, 0.2066, None), ("I", "A", 8, 1.0): (0.4713, 0.1432, 0.5397, None),
    ("I", "A", 8, 2.0): (0.6754, 0.3028, 0.9463, None),
    ("II", "A", 8, 1.0): (0.4713, 0.1432, 0.5397, None), ("II", "A", 9, 1.0): (0.1874, 0.0369, 0.0352, None),
    ("II", "A", 20, 1.0): (0.0232, 0.0083, 0.1009, None),
    ("III", "A", 8, 3.0): (0.7885, 0.4710, 1.018, None), ("III", "A", 20, 3.0): (0.2673, 0.0328, 0.9346, None),
    ("IV", "A", 20, 2.0): (0.1260, 0.0179, 0.2284, 7.47), ("IV", "B", 20, 2.0): (0.9794, 0.0612, 0.4294, 67.16),
}


def motion(params: dict, which: str) -> tuple[tuple, float, tuple]:
    """(axis (3,), angle_deg, T (3,)) of motion "A" or "B"."""
    k = f"motion_{which.lower()}_"
    axis = np.cos(np.radians(params[k + "direction_angles"]))
    rx, ry = params[k + "ratios"]
    dz = params["delta_z"]
    return tuple(axis), params[k + "angle_deg"], (rx * dz, ry * dz, dz)


def cells(params: dict) -> list[tuple]:
    """(table, motion, n_points, perturbation_pct) of every table cell, in table order."""
    out = [("I", "A", params["n_points"], p) for p in params["perturbations_pct"]]
    out += [("II", "A", n, params["table2_perturbation_pct"]) for n in params["n_points_table2"]]
    out += [("III", "A", n, params["table3_perturbation_pct"]) for n in params["n_points_table3"]]
    out += [("IV", m, params["n_points_table4"], params["table4_perturbation_pct"]) for m in "AB"]
    return out


def units(params: dict) -> list[Unit]:
    us = []
    for _, m, n, p in cells(params):
        axis, angle, T = motion(params, m)
        scene = dict(n_points=n, axis=axis, angle_deg=angle, T=T, object_size=params["object_size"],
                     object_distance=params["object_distance"])
        us.append(Unit(perturbed_trials, dict(trials=params["trials"], scene=scene, perturbation_pct=p)))
    return us


def summarize(params: dict, results: list) -> Finding:
    rows = []
    med = {}
    for (tab, m, n, p), u in zip(cells(params), results):
        for j, a in enumerate(ALGS):
            v = np.nanmedian(u[:, j, :], axis=0) if np.any(~np.isnan(u[:, j, 0])) else np.full(4, np.nan)
            ref = PAPER.get((tab, m, n, p)) if a == "tsai-huang" else None
            ref = tuple(np.nan if x is None else x for x in ref) if ref else (np.nan,) * 4
            rows.append((tab, m, n, p, a, *v, *ref))
            med[(tab, m, n, a)] = v
    th = {k[:3]: v for k, v in med.items() if k[3] == "tsai-huang"}
    wg = {k[:3]: v for k, v in med.items() if k[3] == "weng"}
    checks = []
    ours = [r for r in rows if r[COLUMNS.index("algorithm")] == "tsai-huang"]
    rows1 = [r for r in ours if r[COLUMNS.index("table")] == "I"]
    e1 = columns_of(COLUMNS, rows1, ERRORS[:3])     # E, R, T-ratio errors of Table I
    # E and R grow strictly; the translation-ratio error grows until it saturates near 100%
    # (the paper's own 54% -> 95% at 1-2%).
    d = np.diff(e1, axis=0)
    mono = bool(np.all(d[:, :2] > 0) and np.all((d[:, 2] > 0) | (e1[:-1, 2] > 0.9)))
    checks.append((mono, "Table I: the errors grow with the perturbation "
                         f"(E {' -> '.join(f'{v:.3g}' for v in e1[:, 0])}; R "
                         f"{' -> '.join(f'{v:.3g}' for v in e1[:, 1])}; T ratios "
                         f"{' -> '.join(f'{v:.3g}' for v in e1[:, 2])})"))
    n2 = params["n_points_table2"]
    r2 = [th[("II", "A", n)] for n in n2]
    ok2 = all(r2[k][0] < r2[0][0] and r2[k][1] < r2[0][1] for k in range(1, len(r2)))
    checks.append((ok2, f"Table II (1%): more points reduce E and R "
                        f"(E {', '.join(f'{n}: {v[0]:.3g}' for n, v in zip(n2, r2))}; "
                        f"R {', '.join(f'{n}: {v[1]:.3g}' for n, v in zip(n2, r2))})"))
    n3 = params["n_points_table3"]
    a3, b3 = th[("III", "A", n3[0])], th[("III", "A", n3[-1])]
    gain_R, gain_T = a3[1] / b3[1], a3[2] / b3[2]
    checks.append((gain_R > 3 and gain_R > 2 * gain_T,
                   f"Table III (3%): {n3[0]} -> {n3[-1]} points cut the R error {gain_R:.1f}x but "
                   f"the translation-ratio error only {gain_T:.1f}x"))
    n4 = params["n_points_table4"]
    A4, B4 = th[("IV", "A", n4)], th[("IV", "B", n4)]
    checks.append((bool(np.all(B4 > A4)),
                   f"Table IV (2%, {n4} points): the small motion B is worse than A for E "
                   f"({B4[0]:.3g} vs {A4[0]:.3g}), R ({B4[1]:.3g} vs {A4[1]:.3g}), T ratios "
                   f"({B4[2]:.3g} vs {A4[2]:.3g}) and eps cond(H) ({B4[3]:.3g} vs {A4[3]:.3g})"))
    w_better = sum(wg[k][1] < th[k][1] for k in th)
    ok = all(c for c, _ in checks)
    verdict = (f"{verdict_head(ok)} (medians over {params['trials']} trials, "
               f"Tsai-Huang's algorithm): " + "; ".join(f"{t} [{'ok' if c else 'FAILS'}]" for c, t in checks)
               + f".  Weng et al.'s algorithm on the same data has the smaller R error in {w_better} of "
               f"{len(th)} cells.")
    return Finding(rows=rows, verdict=verdict, reproduced=ok)


def plot(result: ExperimentResult) -> "Figure":
    """The four tables, ours (median) against the paper's, as bar charts of E, R, T-ratio errors."""
    fig, axes = plotting.panels(4, ["Table I: vs perturbation (8 points)", "Table II: vs points (1%)",
                                    "Table III: vs points (3%)", "Table IV: motion A vs B (2%, 20 points)"],
                                "", "relative error", f"Tsai & Huang (1984) Tables I-IV - {result.figure}",
                                width=3.4, logy=True)
    names = ("E", "R", "T ratios")
    for ax, tab in zip(axes, ("I", "II", "III", "IV")):
        sel = lambda r: r["table"] == tab and r["algorithm"] == "tsai-huang"     # noqa: E731
        if tab == "I":
            labels = [f"{v:g}%" for v in result.column("perturbation_pct", sel)]
        elif tab == "IV":
            labels = list(result.column("motion", sel))
        else:
            labels = [f"n={v}" for v in result.column("n_points", sel)]
        x = np.arange(len(labels))
        for k, (c, pc) in enumerate(zip(("E_error", "R_error", "T_ratio_error"),
                                        ("paper_E_error", "paper_R_error", "paper_T_ratio_error"))):
            bars = ax.bar(x + (k - 1) * 0.27, np.maximum(result.column(c, sel), 1e-17), 0.25,
                          label=f"{names[k]} (ours)")
            ax.scatter(x + (k - 1) * 0.27, np.where(result.column(pc, sel) > 0, result.column(pc, sel), np.nan),
                       marker="_", s=120, color="k", zorder=3, label="paper" if k == 0 else None)
            del bars
        ax.set_xticks(x)
        ax.set_xticklabels(labels, fontsize=7)
        ax.set_ylim(1e-3, 3)
    return plotting.finalize(fig, axes)


EXPERIMENT = Experiment(
    "tsai-huang-tables", "errors vs perturbation of (X', Y') and vs number of points, motions A and B",
    "Table I: even 1% perturbation gives significant errors; Table II: more points reduce the error "
    "drastically (1%); Table III: at 3% more points still reduce R's error significantly but not "
    "the translation's; Table IV: a small motion (B) gives much larger errors and eps cond(H)",
    DEFAULTS, COLUMNS, units, summarize, plot)

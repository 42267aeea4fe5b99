"""``batch --closure``: the ground-truth-free check of the error bars (closure.py) over every
triplet of consecutive views i, i+1, i+2 of a folder, from the pairs (i, i+1), (i+1, i+2) and
(i, i+2).  Triplets with a failed or degenerate pair, or one without an error estimate, are
left out and counted."""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..closure import PairEstimate, TripletClosure, calibration_curve, close_triplet
from .plan import PairJob, natural_key
from .record import PairSummary

if TYPE_CHECKING:  # matplotlib is imported where it is used
    from matplotlib.axes import Axes

#: Columns a triplet adds to summary.csv (empty on pair rows).
CLOSURE_COLUMNS = ["image3", "closure_angle_deg", "closure_std_deg", "closure_mahalanobis2",
                   "closure_p_value", "coplanarity_z", "coplanarity_p_value"]


@dataclass(frozen=True)
class TripletSummary:
    """Views image1, image2, image3 (consecutive) of a folder and their closure (None when left
    out, with the reason in ``error``)."""

    folder: str
    image1: str
    image2: str
    image3: str
    closure: TripletClosure | None
    error: str | None = None

    def columns(self, columns: Sequence[str]) -> dict:
        """A summary.csv row: status "triplet" (or "triplet-left-out"), the closure columns."""
        c = self.closure
        row = dict.fromkeys(columns)
        row.update(folder=self.folder, image1=self.image1, image2=self.image2, image3=self.image3,
                   status="triplet" if c else "triplet-left-out", error=self.error)
        if c is not None:
            z = c.coplanarity / c.coplanarity_std if np.isfinite(c.coplanarity_std) else None
            row.update(closure_angle_deg=c.angle_deg, closure_std_deg=c.std_deg,
                       closure_mahalanobis2=c.mahalanobis2, closure_p_value=c.p_value,
                       coplanarity_z=z,
                       coplanarity_p_value=c.coplanarity_p if np.isfinite(c.coplanarity_p) else None)
        return row


def _estimate(s: PairSummary | None) -> tuple[PairEstimate | None, str | None]:
    if s is None:
        return None, "pair not processed"
    if s.status != "ok":
        return None, f"{s.image1}-{s.image2} {s.status}"
    if s.cov_omega is None or s.T is None:
        return None, f"{s.image1}-{s.image2} has no error estimate"
    return PairEstimate(R=s.R, T=s.T, cov_omega=s.cov_omega, cov_T=s.cov_T,
                        cov_omega_T=s.cov_omega_T), None


def triplets(jobs: Sequence[PairJob], summaries: Sequence[PairSummary]) -> list[TripletSummary]:
    """Every triplet a < b < c of a folder whose three pairs (a, b), (b, c), (a, c) were
    planned, in folder then image order: (i, i+1, i+2) for --closure's added pairs, more with
    --pairs window=K or all (O(n K^2) triplets)."""
    by_pair = {(s.folder, s.image1, s.image2): s for s in summaries}
    later: dict[str, dict[str, set[str]]] = {}
    for j in jobs:
        later.setdefault(j.folder, {}).setdefault(j.image1.name, set()).add(j.image2.name)
    out = []
    for folder, succ in later.items():
        for a in sorted(succ, key=natural_key):
            for b in sorted(succ[a], key=natural_key):
                for c in sorted(succ[a] & succ.get(b, set()), key=natural_key):
                    got = [_estimate(by_pair.get((folder, u, v))) for u, v in ((a, b), (b, c), (a, c))]
                    reasons = [r for _, r in got if r]
                    closure = None if reasons else close_triplet(*(e for e, _ in got))
                    out.append(TripletSummary(folder=folder, image1=a, image2=b, image3=c,
                                              closure=closure, error="; ".join(reasons) or None))
    return out


def closure_stats(trips: Sequence[TripletSummary]) -> dict:
    """summary.json's "closure": counts, the fraction of rotation closures within 2 predicted
    std (sigma_c of the angle, and the chi2(3) 95% test), the median closure / sigma_c, the
    coplanarity test's fraction within 2 std, and the calibration curve (observed against
    expected chi2(3) quantiles of the Mahalanobis distances)."""
    done = [t.closure for t in trips if t.closure is not None]
    stats = {"triplets": len(trips), "evaluated": len(done), "left_out": len(trips) - len(done)}
    if not done:
        return stats
    ratio = np.array([c.angle_deg / c.std_deg for c in done])
    z = np.array([abs(c.coplanarity / c.coplanarity_std) for c in done
                  if np.isfinite(c.coplanarity_std)])
    stats.update(
        rotation_within_2sigma=int(np.sum(ratio <= 2)),
        rotation_within_2sigma_fraction=float(np.mean(ratio <= 2)),
        rotation_chi2_95_fraction=float(np.mean([c.p_value >= 0.05 for c in done])),
        median_closure_over_sigma=float(np.median(ratio)),
        median_closure_deg=float(np.median([c.angle_deg for c in done])),
        median_sigma_deg=float(np.median([c.std_deg for c in done])),
        coplanarity_within_2sigma_fraction=float(np.mean(z <= 2)) if len(z) else None,
        calibration_curve=calibration_curve([c.mahalanobis2 for c in done]))
    return stats


def draw_calibration(ax: "Axes", stats: dict) -> None:
    """The calibration plot of the closure: observed against expected chi2(3) quantiles on the
    given matplotlib Axes (the diagonal = honest error bars)."""
    curve = stats["calibration_curve"]
    e, o = np.array(curve["expected"]), np.array(curve["observed"])
    top = max(e.max(), o.max(), 1.0) * 1.05
    ax.plot([0, top], [0, top], color="0.5", lw=1, ls="--", label="honest error bars")
    ax.plot(e, o, "o", color="C0", ms=5, ls="none", label=f"{len(o)} triplets")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_xlabel("expected chi2(3) quantile")
    ax.set_ylabel("observed closure Mahalanobis distance")
    ax.set_title(f"triplet closure: {stats['rotation_within_2sigma_fraction']:.0%} within 2 sigma",
                 fontsize=10)
    ax.legend(fontsize=9, frameon=False, loc="upper left")

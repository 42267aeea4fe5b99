"""PairSummary: what a batch keeps of one pair, built once from its JSON report.

It travels from the worker to the summary as this typed record: into the completion marker
(``to_json`` / ``from_json``), through ground truth (``R``, ``T`` as matrices), and is turned
into the flat ``summary.csv`` / ``summary.json`` columns only by ``columns()`` at the writer.
"""

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

#: Columns of summary.csv (summary.json rows carry the same keys).
COLUMNS = [
    "folder", "image1", "image2", "status", "error", "configuration", "used",
    "rotation_angle_deg", "rotvec_x", "rotvec_y", "rotvec_z", "t_x", "t_y", "t_z",
    "rotation_std_deg", "rotation_angle_std_deg", "translation_std_deg",
    "E_rel", "T_rel", "R_rel", "image_error_px", "sigma_px", "degenerate",
    "crosscheck_rotation_diff_deg", "crosscheck_translation_diff_deg", "crosscheck_disagrees",
    "rotation_error_deg", "translation_error_deg", "time_s", "resumed", "out_dir",
]

_ARRAYS = {"R": (3, 3), "T": (3,), "cov_omega": (3, 3), "cov_T": (3, 3), "cov_omega_T": (3, 3)}


def _array(v: list | None) -> np.ndarray | None:
    return None if v is None else np.array(v, float)


@dataclass(frozen=True, eq=False)
class PairSummary:
    """One pair of a batch.

    status: "ok", "degenerate" (files written, reason in ``error``) or "failed" (reason in
    ``error``, no files).  R (3, 3) and T (3,) (unit direction, None when T ~ 0) are the
    motion ``x2 = R @ x1 + T`` (camera 1 to camera 2); None for a failed pair.  The ``*_std_deg``
    are the Section III estimated errors (Weng et al. 1989), ``*_error_deg``
    the actual errors against ground truth (None without it).
    """

    folder: str
    image1: str
    image2: str
    status: str
    out_dir: str
    error: str | None = None
    configuration: str | None = None
    used: int | None = None
    R: np.ndarray | None = None
    T: np.ndarray | None = None
    rotation_angle_deg: float | None = None
    rotation_std_deg: float | None = None
    rotation_angle_std_deg: float | None = None
    translation_std_deg: float | None = None
    E_rel: float | None = None
    T_rel: float | None = None
    R_rel: float | None = None
    image_error_px: float | None = None
    sigma_px: float | None = None
    degenerate: bool | None = None
    crosscheck_rotation_diff_deg: float | None = None
    crosscheck_translation_diff_deg: float | None = None
    crosscheck_disagrees: bool | None = None
    rotation_error_deg: float | None = None
    translation_error_deg: float | None = None
    time_s: float | None = None
    resumed: bool = False
    cov_omega: np.ndarray | None = None
    cov_T: np.ndarray | None = None
    cov_omega_T: np.ndarray | None = None

    @classmethod
    def from_report(cls, report: dict, *, folder: str, image1: str, image2: str,
                    out_dir: str) -> "PairSummary":
        """The summary of a processed pair from its ``twoview.report/1`` dict (the JSON
        contract: ``motion``, ``estimated_errors``, ``correspondences``, ``image_error``,
        ``crosscheck``, ``warnings``)."""
        m, e, x = report["motion"], report["estimated_errors"], report["crosscheck"] or {}
        degenerate = bool(e["degenerate"])
        t = m["translation_direction"]
        return cls(folder=folder, image1=image1, image2=image2, out_dir=out_dir,
                   status="degenerate" if degenerate else "ok",
                   error="; ".join(report["warnings"]) if degenerate else None,
                   configuration=(report.get("configuration") or {}).get("configuration"),
                   used=report["correspondences"]["used"],
                   R=np.array(m["R"], float), T=None if t is None else np.array(t, float),
                   rotation_angle_deg=m["rotation_angle_deg"],
                   rotation_std_deg=e["rotation_std_deg"],
                   rotation_angle_std_deg=e["rotation_angle_std_deg"],
                   translation_std_deg=e["translation_direction_std_deg"],
                   E_rel=e["E_rel"], T_rel=e["T_rel"], R_rel=e["R_rel"],
                   image_error_px=report["image_error"]["pixels"], sigma_px=e["sigma_px"],
                   degenerate=degenerate,
                   crosscheck_rotation_diff_deg=x.get("rotation_diff_deg"),
                   crosscheck_translation_diff_deg=x.get("translation_diff_deg"),
                   crosscheck_disagrees=x.get("disagrees"),
                   **{k: _array(e.get(key)) for k, key in (
                       ("cov_omega", "rotation_covariance_rad2"),
                       ("cov_T", "translation_direction_covariance"),
                       ("cov_omega_T", "rotation_translation_covariance"))})

    @classmethod
    def failed(cls, *, folder: str, image1: str, image2: str, out_dir: str, error: str,
               time_s: float | None = None) -> "PairSummary":
        """A pair that could not be processed (no files of this run)."""
        return cls(folder=folder, image1=image1, image2=image2, out_dir=out_dir,
                   status="failed", error=error, time_s=time_s)

    def replace(self, **changes: Any) -> "PairSummary":
        """A copy with some fields changed (dataclasses.replace)."""
        return replace(self, **changes)

    def to_json(self) -> dict:
        """Every field as JSON types (R, T as nested lists), for the completion marker."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for k in _ARRAYS:
            d[k] = None if d[k] is None else d[k].tolist()
        return d

    @classmethod
    def from_json(cls, d: dict) -> "PairSummary":
        """Inverse of ``to_json``.  Raises KeyError / TypeError / ValueError for a malformed
        dict (a marker of another version: the caller redoes the pair)."""
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        for k, shape in _ARRAYS.items():
            if kw.get(k) is not None:
                a = np.array(kw[k], float)
                if a.shape != shape:
                    raise ValueError(f"{k} has shape {a.shape}, expected {shape}")
                kw[k] = a
        return cls(**kw)

    def columns(self) -> dict:
        """The flat summary.csv / summary.json row (keys COLUMNS): R as its rotation vector
        (radians, ``linalg.rotation_log``), T as t_x, t_y, t_z."""
        from ..motion.linalg import rotation_log
        rv = [None] * 3 if self.R is None else [float(v) for v in rotation_log(self.R)]
        t = [None] * 3 if self.T is None else [float(v) for v in self.T]
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _ARRAYS}
        d.update(rotvec_x=rv[0], rotvec_y=rv[1], rotvec_z=rv[2], t_x=t[0], t_y=t[1], t_z=t[2])
        return {c: d[c] for c in COLUMNS}

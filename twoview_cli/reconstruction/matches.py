"""PairMatches: what a reconstruction keeps of one pair (its used correspondences, its motion
and the motion's covariance), saved beside the pair's outputs as ``matches.npz`` so that
``--resume`` can rebuild a model without redoing the pair."""

import io
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..pipeline import PairResult

#: The file a pair keeps for --reconstruct, in its output folder.
MATCHES_FILE = "matches.npz"


@dataclass(frozen=True, eq=False)
class PairMatches:
    """One pair's contribution to a model.

    image1, image2: file names in the folder; x1_px, x2_px (M, 2): the used (inlier)
    correspondences in each image's pixels (OpenCV origin: centre of the top-left pixel);
    colours (M, 3) uint8 RGB of image 1 there; R (3, 3), T (3,) unit: ``x2 = R x1 + T``
    (cam2_from_cam1); cov_omega (3, 3) rad^2 of the right rotation perturbation
    ``R_est = R exp([w]_x)``, or None without an error estimate; inflation: the pair's
    variance factor for the flow errors' spatial correlation (noise.correlation_inflation);
    cov_T (3, 3): of T's direction, or None (no estimate, or a matches.npz from before it).
    """

    image1: str
    image2: str
    x1_px: np.ndarray
    x2_px: np.ndarray
    colours: np.ndarray
    R: np.ndarray
    T: np.ndarray
    cov_omega: np.ndarray | None
    inflation: float = 1.0
    cov_T: np.ndarray | None = None

    def to_bytes(self) -> bytes:
        """The .npz bytes (numpy's format; no pickled objects)."""
        buf = io.BytesIO()
        arrays = {"x1_px": self.x1_px, "x2_px": self.x2_px, "colours": self.colours,
                  "R": self.R, "T": self.T, "names": np.array([self.image1, self.image2]),
                  "inflation": np.array(float(self.inflation))}
        for key in ("cov_omega", "cov_T"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def read(cls, path: str | Path) -> "PairMatches":
        """Read a matches.npz.  Raises InputError when it is missing or malformed."""
        try:
            with np.load(path, allow_pickle=False) as z:
                names = [str(s) for s in z["names"]]
                return cls(image1=names[0], image2=names[1], x1_px=z["x1_px"].astype(float),
                           x2_px=z["x2_px"].astype(float), colours=z["colours"].astype(np.uint8),
                           R=z["R"].astype(float), T=z["T"].astype(float),
                           cov_omega=z["cov_omega"].astype(float) if "cov_omega" in z else None,
                           inflation=float(z["inflation"]) if "inflation" in z else 1.0,
                           cov_T=z["cov_T"].astype(float) if "cov_T" in z else None)
        except (OSError, ValueError, KeyError, IndexError) as e:
            raise InputError(f"{path}: not a readable {MATCHES_FILE} ({e})") from e


def matches_from_result(result: "PairResult") -> PairMatches:
    """The PairMatches of a pipeline.PairResult: its used samples, valid (finite, in front of
    both cameras when the structure is known)."""
    used = np.flatnonzero(result.used)
    m = result.motion
    ok = np.isfinite(result.x2_px[used]).all(1)
    if m.points1 is not None and len(m.points1) == len(used):
        ok &= np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
    e = result.errors
    cov = None if e is None else np.asarray(e.cov_omega, float)
    return PairMatches(image1=Path(result.image1).name, image2=Path(result.image2).name,
                       x1_px=result.x1_px[used][ok], x2_px=result.x2_px[used][ok],
                       colours=np.asarray(result.colours)[ok], R=np.asarray(m.R, float),
                       T=np.asarray(m.T, float), cov_omega=cov,
                       inflation=float(result.noise.inflation),
                       cov_T=None if e is None else np.asarray(e.cov_T, float))


def write_matches(result: "PairResult", folder: Path) -> None:
    """Write the PairMatches of a pipeline.PairResult into a pair's (staging) folder as
    MATCHES_FILE, atomically: batch.process_pair's extra_output for ``--reconstruct``."""
    from ..fileio import write_bytes_atomic
    write_bytes_atomic(Path(folder) / MATCHES_FILE, matches_from_result(result).to_bytes())

"""Do the two images overlap at all?  The evidence of the correspondence and rejection stages,
and the rule that refuses a pair when it is absent (exit 3, "the images may not overlap").

Three independent signals, each a fraction so that it does not depend on the grid size:

* ``kept_fraction``: samples that passed the forward-backward and in-image tests, over all
  samples.  Dense flow returns a vector everywhere; on images that show different things the
  backward flow does not come back to the start, so most samples fail.
* ``guidance_inliers``: SIFT matches (ratio test) and MAGSAC++ homography inliers of the
  guidance stage (correspondences/guidance.py; 0 with ``--guidance none``).
* ``inlier_fraction``: MAGSAC++ essential-matrix inliers over all samples: the share of the
  image that one rigid motion explains.  Five points always fit *some* E, so on noise a few
  dozen inliers among a thousand samples are still found.
* ``inlier_ratio``: the same inliers over the kept samples.  On noise ~10 % of the samples
  pass the forward-backward check by chance, as many as on a chessboard view whose background
  is blank, but only a third of those fit one motion; on a real pair nearly all of them do.

* ``mirror``: the mirror test of the guidance's SIFT (correspondences/mirror.py): image 1's
  features matched to image 2's mirrored ones, the homography inliers among them against the
  direct matches' fundamental-matrix inliers.  An image against its own mirror image (or a
  mirrored photograph of the scene) shares its mirror-symmetric parts with image 1, which is
  enough for the flow and for SIFT on a periodic pattern (a chessboard) to find a consistent
  "motion"; its mirrored matches are the ones that line up.

The rule refuses on the inlier fraction and the inlier ratio, and when the mirrored matches
dominate the direct ones; the kept fraction and the guidance's matches are reported with them (the kept fraction alone does not separate a
chessboard from noise, and SIFT finds as many ratio-test matches between unrelated
photographs, <= 15, as on the hardest chessboard pair, 8).

The thresholds are measured (bench/bench_overlap.py, table in bench/README.md): real
overlapping pairs (fountain-P11 at spacings 1-5, the chessboard views, the Sony panorama's
neighbours) against two noise images, an image against its mirror image and unrelated scenes.
"""

from dataclasses import asdict, dataclass

import numpy as np

from .correspondences.mirror import MirrorEvidence
from .errors import EstimationError, InputError


@dataclass(frozen=True)
class OverlapOptions:
    """min_inlier_fraction: essential-matrix inliers over all samples below which the pair
    is refused; min_inlier_ratio: essential-matrix inliers over the flow-consistent samples
    below which it is refused.  Measured (bench/README.md, the overlap table): the overlapping
    pairs that give a motion have >= 0.056 and >= 0.74; mirror and unrelated pairs <= 0.015
    of the samples; noise pairs <= 0.069 and <= 0.64 (40 pairs).

    Image 2 looks mirrored when at least min_mirrored_inliers of the mirrored matches fit one
    homography and more than mirror_ratio times the direct matches' fundamental-matrix
    inliers.  Measured (bench/README.md, the mirror columns): overlapping pairs <= 60 mirrored
    inliers and <= 1.6 times their direct ones (chessboards, whose mirror image is a
    chessboard); mirrored pairs >= 252 and >= 5.0; noise and unrelated scenes <= 16.

    min_weak_inliers: a pair below min_inlier_fraction whose inliers are still at least this
    many, and min_inlier_ratio of the kept samples, is not refused: its evidence is weak but
    there (a small object seen from far apart: the masked fountain 4 views apart, 29 samples at
    0.83 of the kept), so its pose is computed and flagged degenerate (``weak``, conditioning.py).
    Noise and unrelated scenes never reach the ratio, whatever their count (noise <= 0.64,
    above; unrelated <= 0.62, bench/README.md)."""

    min_inlier_fraction: float = 0.05
    min_inlier_ratio: float = 0.70
    min_weak_inliers: int = 20
    min_mirrored_inliers: int = 50
    mirror_ratio: float = 3.0

    def __post_init__(self):
        for name in ("min_inlier_fraction", "min_inlier_ratio"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise InputError(f"{name} must be in [0, 1), got {v}")
        if not (self.min_mirrored_inliers >= 5 and self.mirror_ratio >= 1.0 and self.min_weak_inliers >= 8):
            raise InputError(f"min_mirrored_inliers must be >= 5, mirror_ratio >= 1 and "
                             f"min_weak_inliers >= 8, got {self.min_mirrored_inliers}, "
                             f"{self.mirror_ratio} and {self.min_weak_inliers}")


@dataclass(frozen=True)
class OverlapEvidence:
    """sampled: samples; kept: passed the flow tests; essential_inliers: MAGSAC++'s E
    inliers among the kept ones; guidance: "homography" or "scale" (the guidance fell back
    or was not asked), guidance_matches / guidance_inliers its SIFT matches and inliers;
    mirror: the mirror test (None when no SIFT ran: ``--guidance none``)."""

    sampled: int
    kept: int
    essential_inliers: int
    guidance: str
    guidance_matches: int
    guidance_inliers: int
    mirror: MirrorEvidence | None = None

    @property
    def kept_fraction(self) -> float:
        return self.kept / self.sampled if self.sampled else 0.0

    @property
    def inlier_fraction(self) -> float:
        """E inliers over all samples."""
        return self.essential_inliers / self.sampled if self.sampled else 0.0

    @property
    def weak(self) -> bool:
        """Below OverlapOptions' min_inlier_fraction: a pair that passed on its count of inliers."""
        return self.inlier_fraction < OverlapOptions().min_inlier_fraction

    @property
    def inlier_ratio(self) -> float:
        """E inliers over the kept samples (NaN when none was kept)."""
        return self.essential_inliers / self.kept if self.kept else float("nan")

    def to_dict(self) -> dict:
        """report.json's ``overlap`` object (JSON types)."""
        d = asdict(self)
        d.update(kept_fraction=self.kept_fraction, inlier_fraction=self.inlier_fraction,
                 inlier_ratio=None if not np.isfinite(self.inlier_ratio) else self.inlier_ratio)
        return d

    def describe(self) -> str:
        """The evidence in one clause (the refusal's message)."""
        ratio = "n/a" if not self.kept else f"{self.inlier_ratio:.2f}"
        return (f"{self.kept} of {self.sampled} samples ({self.kept_fraction:.0%}) passed the "
                f"forward-backward check, {self.essential_inliers} ({self.inlier_fraction:.1%} "
                f"of the samples, {ratio} of the kept) fit one essential matrix, guidance: "
                f"{self.guidance_matches} SIFT matches, {self.guidance_inliers} homography inliers"
                + ("" if self.guidance == "homography" else " (not used)")
                + ("" if self.mirror is None else
                   f"; mirror test: {self.mirror.mirrored_inliers} mirrored matches on one "
                   f"homography, {self.mirror.direct_inliers} direct on one epipolar geometry"))


def overlap_evidence(sampled: int, keep: np.ndarray, essential: np.ndarray,
                     guidance) -> OverlapEvidence:
    """The evidence from the stages' outputs: keep (N,) bool the flow-consistent samples,
    essential (K,) bool MAGSAC's inliers among them, guidance a correspondences.Guidance (or
    None).  -> OverlapEvidence."""
    g = guidance
    return OverlapEvidence(sampled=int(sampled), kept=int(np.count_nonzero(keep)),
                           essential_inliers=int(np.count_nonzero(essential)),
                           guidance="scale" if g is None else g.kind,
                           guidance_matches=0 if g is None else int(g.matches),
                           guidance_inliers=0 if g is None else int(g.inliers),
                           mirror=None if g is None else g.mirror)


def is_mirrored(mirror: MirrorEvidence | None, options: OverlapOptions = OverlapOptions()) -> bool:
    """True when the mirror test's mirrored matches dominate (OverlapOptions; False without
    the test)."""
    return bool(mirror is not None and mirror.mirrored_inliers >= options.min_mirrored_inliers
                and mirror.mirrored_inliers > options.mirror_ratio * mirror.direct_inliers)


def check_not_mirrored(mirror: MirrorEvidence | None,
                       options: OverlapOptions = OverlapOptions()) -> None:
    """Raise EstimationError ("the images may not overlap: image 2 looks like a mirror image of
    image 1", with the counts) when ``is_mirrored``."""
    if is_mirrored(mirror, options):
        raise EstimationError(
            f"the images may not overlap: image 2 looks like a mirror image of image 1 "
            f"({mirror.mirrored_inliers} of image 1's SIFT features match image 2's mirrored "
            f"ones on one homography, against {mirror.direct_inliers} direct matches on one "
            f"epipolar geometry; a real pair has fewer than {options.min_mirrored_inliers} or at "
            f"most {options.mirror_ratio:g} times as many); flip image 2 back if it was mirrored")


def overlaps(evidence: OverlapEvidence, options: OverlapOptions = OverlapOptions()) -> bool:
    """True unless the inliers are too few a fraction of the samples (and fewer than
    min_weak_inliers), or of the kept ones, or image 2 looks mirrored (module docstring)."""
    enough = (evidence.inlier_fraction >= options.min_inlier_fraction
              or evidence.essential_inliers >= options.min_weak_inliers)
    return bool(enough and evidence.kept and evidence.inlier_ratio >= options.min_inlier_ratio
                and not is_mirrored(evidence.mirror, options))


def check_overlap(evidence: OverlapEvidence, options: OverlapOptions = OverlapOptions()) -> None:
    """Raise EstimationError ("the images may not overlap", with the evidence) unless
    ``overlaps``; "image 2 looks like a mirror image of image 1" first when it does."""
    check_not_mirrored(evidence.mirror, options)
    if not overlaps(evidence, options):
        raise EstimationError(
            f"the images may not overlap: {evidence.describe()} (an overlapping pair has at "
            f"least {options.min_inlier_fraction:.0%} of the samples, or {options.min_weak_inliers}, "
            f"and {options.min_inlier_ratio:.0%} of the kept ones on one motion)")

"""The correspondence stage: SIFT matches and homography guidance (guidance.py), the dense map
interpolated from the matches (interpolated.py), the per-pair choice between them (guided.py),
the mirror test on the same SIFT features (mirror.py), samples (sampling.py), dense flow and
its checks (flow.py, subpixel.py), the SIFT matches re-tracked as correspondences where the
flow fails (sparse.py), per-point noise shapes (noise.py), robust outlier rejection
(robust.py); synthetic_warp.py makes pairs with known flow, synthetic_turntable.py an object
on black photographed all round with known cameras.  One module per step."""

from .flow import Correspondences, find_correspondences
from .guidance import Guidance
from .robust import essential_inliers

__all__ = ["Correspondences", "Guidance", "find_correspondences", "essential_inliers"]

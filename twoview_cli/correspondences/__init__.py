"""The correspondence stage: homography guidance (guidance.py), samples (sampling.py), dense
flow and its checks (flow.py, subpixel.py), per-point noise shapes (noise.py), robust outlier
rejection (robust.py); synthetic_warp.py makes pairs with known flow.  One module per step."""

from .flow import Correspondences, find_correspondences
from .guidance import Guidance
from .robust import essential_inliers

__all__ = ["Correspondences", "Guidance", "find_correspondences", "essential_inliers"]

"""The correspondence stage: dense flow sampled on a grid, forward-backward and out-of-image
checks, robust outlier rejection.  One module per step."""

from .flow import Correspondences, find_correspondences
from .robust import essential_inliers

__all__ = ["Correspondences", "find_correspondences", "essential_inliers"]

"""The independent cross-check: its own correspondences (SIFT, matches.py), COLMAP's relative
pose on them with COLMAP's camera model (colmap_pose.py, the pycolmap adapter), or COLMAP's
homography where twoview's motion comes from one (homography_pose.py), that pose's covariance
(uncertainty.py), the chi-square rule and its record (rule.py); check.py runs them as one
step."""

from .check import cross_check
from .matches import Matches, matches_from_guidance, sift_matches
from .rule import CrossCheck

__all__ = ["CrossCheck", "Matches", "cross_check", "matches_from_guidance", "sift_matches"]

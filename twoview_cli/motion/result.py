"""The one result type every motion algorithm returns."""

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class MotionResult:
    """Motion and structure from two views, ``x2 = R @ x1 + T`` (camera 1 -> camera 2).

    Attributes (N = number of correspondences):
      algorithm, rotation_method: what produced it.
      E (3, 3): essential matrix, ``||E|| = sqrt(2)``, ``E = [T_s]_x R`` (Weng et al. (2.29)).
      h (9,): unit solution of (2.10) (column-stacked E / sqrt 2).
      eigenvalues (9,): eigenvalues of A^T A, ascending (their gaps carry the conditioning);
      eigenvectors (9, 9): the matching eigenvectors (columns).
      T_s (3,): unit vector with ``E = [T_s]_x R`` after the sign rule (2.13).
      q (4,) or None: unit quaternion of R (scalar first); None for methods without one.
      R (3, 3): rotation, camera 1 -> camera 2.
      T (3,) or None: unit translation direction T-hat; None when T ~ 0 (step 4).
      translation_vanishes: the step-4 test ``||X' x R X|| / (||X'|| ||X||) <= alpha`` for all i.
      depths (N, 2) or None: relative depths ``(z'_i, z_i) / ||T||`` of (2.24)-(2.25).
      points1, points2 (N, 3) or None: rigidity-corrected points at t1 and t2 (end of Sec. II),
        in units of ||T||.
      residuals (N, 2) or None: image distances (d_i, d'_i) in focal units (Sec. V-D).
      image_error: ``sqrt(sum(d_i^2 + d'_i^2) / 2n)`` in focal units, NaN when T ~ 0.
      flags: tuple of warning codes ("rank_deficient", "negative_depths", "translation_vanishes").
    """

    algorithm: str
    rotation_method: str
    E: np.ndarray
    h: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    T_s: np.ndarray
    q: "np.ndarray | None"
    R: np.ndarray
    T: "np.ndarray | None"
    translation_vanishes: bool
    depths: "np.ndarray | None"
    points1: "np.ndarray | None"
    points2: "np.ndarray | None"
    residuals: "np.ndarray | None"
    image_error: float
    flags: tuple = field(default_factory=tuple)

    @property
    def n_points(self):
        return len(self.depths) if self.depths is not None else 0

    @property
    def rotvec(self):
        """Rotation vector (3,), radians: axis * angle."""
        from .linalg import rotation_log
        return rotation_log(self.R)

    @property
    def rotation_angle_deg(self):
        return float(np.degrees(np.linalg.norm(self.rotvec)))

    @property
    def rotation_axis(self):
        """Unit rotation axis (3,); (0, 0, 1) by convention for a null rotation."""
        r = self.rotvec
        n = np.linalg.norm(r)
        return r / n if n > 0 else np.array([0.0, 0.0, 1.0])

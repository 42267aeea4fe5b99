"""The types motion estimators return: the pose and structure every estimator gives
(MotionResult), and the internals of the two linear methods, kept apart and taken only by the
functions that need them (LinearSolution for Section III, LTSolution for the L-T matrix)."""

from dataclasses import dataclass

import numpy as np

from .linalg import rotation_axis, rotation_log


@dataclass(frozen=True)
class MotionResult:
    """Motion and structure from two views, ``x2 = R @ x1 + T`` (camera 1 -> camera 2).

    Attributes (N = number of correspondences):
      algorithm: what produced it ("weng", "weng+sampson", "tsai-huang", "lt").
      R (3, 3): rotation, camera 1 -> camera 2 (always a rotation matrix).
      T (3,) or None: unit translation direction T-hat; None when T ~ 0 (step 4).
      E (3, 3): essential matrix, ``||E|| = sqrt(2)``, ``E = [T_s]_x R`` (Weng et al. (2.29)).
      translation_vanishes: the step-4 test ``||X' x R X|| / (||X'|| ||X||) <= alpha`` for all i.
      depths (N, 2) or None: relative depths ``(z'_i, z_i) / ||T||`` of (2.24)-(2.25).
      points1, points2 (N, 3) or None: rigidity-corrected points at t1 and t2 (end of Sec. II),
        in units of ||T||.
      residuals (N, 2) or None: image distances (d_i, d'_i) in focal units (Sec. V-D).
      image_error: ``sqrt(sum(d_i^2 + d'_i^2) / 2n)`` in focal units, NaN when T ~ 0.
      flags: warning codes ("rank_deficient", "negative_depths", "translation_vanishes",
        "small_e9", "rotation_from_nearest").
    """

    algorithm: str
    R: np.ndarray
    T: np.ndarray | None
    E: np.ndarray
    translation_vanishes: bool
    depths: np.ndarray | None
    points1: np.ndarray | None
    points2: np.ndarray | None
    residuals: np.ndarray | None
    image_error: float
    flags: tuple[str, ...] = ()

    @property
    def n_points(self) -> int:
        return len(self.depths) if self.depths is not None else 0

    @property
    def rotvec(self) -> np.ndarray:
        """Rotation vector (3,), radians: axis * angle."""
        return rotation_log(self.R)

    @property
    def rotation_angle_deg(self) -> float:
        return float(np.degrees(np.linalg.norm(self.rotvec)))

    @property
    def rotation_axis(self) -> np.ndarray:
        """Unit rotation axis (3,) (linalg.rotation_axis: (0, 0, 1) for a null rotation)."""
        return rotation_axis(self.rotvec)


@dataclass(frozen=True)
class LinearSolution:
    """Weng et al. (1989) Section II, steps 1-3: what Section III's error estimation needs.

      E (3, 3): ``sqrt(2) [h1 h4 h7; h2 h5 h8; h3 h6 h9]`` (2.11), signed so that E = [T_s]_x R.
      h (9,): unit solution of (2.10) (column-stacked E / sqrt 2, before the sign of (2.13)).
      eigenvalues (9,): of A^T A, ascending (their gaps carry the conditioning);
      eigenvectors (9, 9): the matching eigenvectors (columns).
      T_s (3,): unit vector with ``E = [T_s]_x R`` after the sign rule (2.13).
      q (4,): unit quaternion of the fitted matrix (R for method "w", R^T for "e").
      R (3, 3): the rotation of step 3.
      rotation_method: "w" (2.18) or "e" (2.16).
    """

    E: np.ndarray
    h: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    T_s: np.ndarray
    q: np.ndarray
    R: np.ndarray
    rotation_method: str

    @property
    def eigenvalue_ratio(self) -> float:
        """lambda_1 / lambda_2 of A^T A: near 1 for a (nearly) degenerate configuration."""
        w = self.eigenvalues
        return float(w[0] / w[1]) if w[1] > 0 else 1.0


@dataclass(frozen=True)
class LTSolution:
    """The L-T composite's own result (Weng et al. Sec. V-A): E by (36) with e9 = 1, T-hat by
    Tsai-Huang's ratio formula and Longuet-Higgins's W (2.17) used as the rotation.

      E (3, 3), W (3, 3): in general *not* orthonormal under noise (that is the method);
      T (3,) unit.  ``orthogonality_error`` is max |W W^T - I|.
    """

    E: np.ndarray
    W: np.ndarray
    T: np.ndarray

    @property
    def orthogonality_error(self) -> float:
        return float(np.max(np.abs(self.W @ self.W.T - np.eye(3))))

"""The homography configurations (planar scene, pure rotation) in the types every estimator
returns: PlanarMotion / RotationMotion -> MotionResult, HomographyCovariance ->
MotionCovariance, so the report, the PLY and batch read one kind of result."""

import numpy as np

from .covariance import MotionCovariance, inverse_right_jacobian
from .linalg import homogeneous, skew, vec
from .planar import HomographyCovariance, PlanarMotion, undecided
from .pure_rotation import RotationMotion
from .quaternion import fit_rotation
from .refined_covariance import covariance_from_parameters
from .result import MotionResult
from .weng1989 import corrected_points


def _distances(residuals: np.ndarray) -> np.ndarray:
    """(N, 2) image distances (forward, backward) of (N, 4) transfer residuals."""
    return np.column_stack([np.hypot(residuals[:, 0], residuals[:, 1]),
                            np.hypot(residuals[:, 2], residuals[:, 3])])


def motion_from_planar(x1_n: np.ndarray, x2_n: np.ndarray, pm: PlanarMotion) -> MotionResult:
    """A planar scene's motion and structure: the plane's depths, the rigidity-corrected points
    (as Sec. II), the transfer residuals as image distances.  x1_n, x2_n (N, 2): the plane's
    points.  -> MotionResult (algorithm "homography-planar")."""
    X1, X2 = homogeneous(x1_n), homogeneous(x2_n)
    p1, p2 = corrected_points(X1, X2, pm.R, pm.T, pm.depths)
    flags = ("negative_depths",) if np.any(~(pm.depths > 0)) else ()
    flags += ("planar_ambiguous",) if pm.ambiguous else ()
    flags += ("planar_undecided",) if undecided(pm) else ()
    return MotionResult(algorithm="homography-planar", R=pm.R, T=pm.T, E=skew(pm.T) @ pm.R,
                        translation_vanishes=False, depths=pm.depths, points1=p1, points2=p2,
                        residuals=_distances(pm.residuals), image_error=pm.image_error,
                        flags=flags)


def motion_from_rotation(rm: RotationMotion) -> MotionResult:
    """A pure rotation: no translation, no depths.  -> MotionResult (algorithm
    "homography-rotation", E = 0, the paper's step 4 "T ~ 0")."""
    return MotionResult(algorithm="homography-rotation", R=rm.R, T=None, E=np.zeros((3, 3)),
                        translation_vanishes=True, depths=None, points1=None, points2=None,
                        residuals=_distances(rm.residuals), image_error=rm.image_error,
                        flags=("translation_vanishes",))


def planar_errors(motion: MotionResult, cov: HomographyCovariance) -> MotionCovariance:
    """The planar motion's covariance as a MotionCovariance: its refinement parameters share
    the Sampson refinement's first five (left rotation perturbation, T-hat tangent)."""
    return covariance_from_parameters(motion, cov.cov_p[:5, :5])


def rotation_errors(motion: MotionResult, cov: HomographyCovariance) -> MotionCovariance:
    """A pure rotation's covariance as a MotionCovariance (E and T-hat: zero blocks, since
    they do not exist; the report gives them as null)."""
    R, cov_p = motion.R, cov.cov_p
    D_R = np.array([vec(skew(e) @ R) for e in np.eye(3)]).T              # (9, 3)
    _, q, _, _ = fit_rotation(np.eye(3), R)
    w, v = q[0], q[1:]
    D_q = 0.5 * np.vstack([-v, w * np.eye(3) - skew(v)])                 # (4, 3)
    cov_omega = R.T @ cov_p @ R
    r = motion.rotvec
    Jinv = inverse_right_jacobian(r)
    zero = np.zeros((3, 3))
    return MotionCovariance(cov_E=np.zeros((9, 9)), cov_T=zero, cov_q=D_q @ cov_p @ D_q.T,
                            cov_R=D_R @ cov_p @ D_R.T, cov_omega=cov_omega, cov_omega_T=zero,
                            cov_rotvec=Jinv @ cov_omega @ Jinv.T, rotvec=r)

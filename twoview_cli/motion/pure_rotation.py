"""Motion of a camera that only rotates (Weng et al. 1989, step 4: T ~ 0), O(n).

With ``T = 0`` every correspondence obeys the infinite homography ``X2 ~ R X1`` of calibrated
coordinates (K2^-1 H_px K1 in pixels), whatever the depths: E = [T]_x R vanishes and neither
T-hat nor the depths exist.  R is the rotation nearest to H / det(H)^(1/3) (SVD), refined on
the symmetric transfer error (homography.py) over ``R <- exp([omega]_x) R``, with the
first-order covariance of homography.py.  A pure rotation is a valid, complete result.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .homography import (calibration_share, coordinate_gradients, levenberg_marquardt,
                         nearest_rotation, noise_share, transfer_jacobian, transfer_residuals)
from .linalg import check_correspondences, homogeneous, rotation_exp, rotation_log, skew
from .planar import HomographyCovariance


@dataclass(frozen=True)
class RotationMotion:
    """A pure rotation ``x2 = R @ x1`` (camera 1 -> camera 2); no translation, no depths.

    R (3, 3); residuals (N, 4): transfer residuals (forward, backward), focal units;
    image_error: their RMS per coordinate, focal units; refined, iterations as PlanarMotion.
    """

    R: np.ndarray
    residuals: np.ndarray
    image_error: float
    refined: bool
    iterations: int

    @property
    def rotvec(self):
        """Rotation vector (3,), radians."""
        return rotation_log(self.R)


def _dh_of(R):
    return np.array([skew(e) @ R for e in np.eye(3)])


def _retract(R, p):
    return rotation_exp(p) @ R


def rotation_from_homography(H: np.ndarray) -> np.ndarray:
    """The rotation nearest to a calibrated infinite homography H (3, 3) (any scale, any
    sign): ``nearest_rotation(H / cbrt(det H))``.  -> (3, 3)."""
    H = np.asarray(H, float)
    d = np.linalg.det(H)
    if H.shape != (3, 3) or not np.isfinite(H).all() or abs(d) < 1e-300:
        raise InputError("H must be a finite, invertible (3, 3) homography")
    return nearest_rotation(H / np.cbrt(d))


def rotation_motion(x1_n: np.ndarray, x2_n: np.ndarray, H: np.ndarray, refine: bool = True,
                    max_iter: int = 50) -> RotationMotion:
    """R of a pure rotation from its infinite homography H (3, 3), ``X2 ~ H X1``, and the
    correspondences x1_n, x2_n (N, 2) (calibrated; pass the homography's inliers)."""
    x1, x2 = check_correspondences(x1_n, x2_n, min_points=2)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    R, it = rotation_from_homography(H), 0
    if refine:
        R, it, _ = levenberg_marquardt(X1, X2, R, lambda R: R, _dh_of, _retract, max_iter)
    r = transfer_residuals(X1, X2, R)
    return RotationMotion(R=R, residuals=r, image_error=float(np.sqrt(np.mean(r ** 2))),
                          refined=bool(refine), iterations=it)


def rotation_linearization(x1_n: np.ndarray, x2_n: np.ndarray,
                           motion: RotationMotion) -> tuple[np.ndarray, np.ndarray]:
    """(J (N, 4, 3), G (N, 4, 4)): the transfer residuals' derivatives with respect to the
    rotation perturbation and to the coordinates, at the refined RotationMotion."""
    x1, x2 = check_correspondences(x1_n, x2_n, min_points=2)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    R = motion.R
    return transfer_jacobian(X1, X2, R, _dh_of(R)), coordinate_gradients(X1, X2, R)


def _from_cov_p(motion: RotationMotion, cov_p: np.ndarray, cond: float) -> HomographyCovariance:
    return HomographyCovariance(cov_p=cov_p, cov_omega=motion.R.T @ cov_p @ motion.R, cov_T=None,
                                cov_normal=None, rotvec=motion.rotvec, condition=float(cond))


def rotation_covariance(x1_n: np.ndarray, x2_n: np.ndarray, motion: RotationMotion,
                        sigma: float | None = None, cov1: np.ndarray | None = None,
                        cov2: np.ndarray | None = None) -> HomographyCovariance:
    """First-order covariance of a refined RotationMotion (cov_T and cov_normal None).

    Noise: one ``sigma`` (focal units) or cov1, cov2 (2, 2) or (N, 2, 2), focal units."""
    return _from_cov_p(motion, *noise_share(*rotation_linearization(x1_n, x2_n, motion), sigma,
                                            cov1, cov2))


def rotation_calibration_covariance(x1_n: np.ndarray, x2_n: np.ndarray, motion: RotationMotion,
                                    dx1_dk: np.ndarray, dx2_dk: np.ndarray,
                                    cov_k: np.ndarray) -> HomographyCovariance:
    """The calibration's share of a refined RotationMotion's covariance (as
    planar.planar_calibration_covariance: dx1_dk, dx2_dk (N, 2, m), cov_k (m, m))."""
    return _from_cov_p(motion, *calibration_share(*rotation_linearization(x1_n, x2_n, motion),
                                                  dx1_dk, dx2_dk, cov_k))

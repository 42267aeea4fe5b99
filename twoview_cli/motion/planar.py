"""Motion from a plane-induced homography: decomposition, refinement and covariance, O(n).

For points on a plane ``n^T X1 = d`` (d > 0, camera-1 coordinates) and ``x2 = R x1 + T``,

    X2 ~ H X1,   H = R + T-hat m^T,   m = ||T|| n / d          (Faugeras & Lustman 1988)

in calibrated coordinates.  The paper's linear algorithm (Weng et al. 1989, (2.10)) is not
determined here: A^T A has a null space of dimension > 1.  Instead H is decomposed
(cv2.decomposeHomographyMat, Malis & Vargas 2007: up to four (R, t, n)), the solutions with
the inliers in front of both cameras are kept, ``z1 = 1 / (m^T X1)`` and
``z2 = (H X1)_3 / (m^T X1)`` (relative to ||T||), and the survivor is refined on the
symmetric transfer error (homography.py) over the 8 parameters
``p = (omega (3), delta (2), dm (3))``: ``R <- exp([omega]_x) R``,
``T-hat <- normalise(T-hat + B delta)`` (B a basis of T-hat's tangent plane), ``m <- m + dm``.

Two views of one plane leave a two-fold ambiguity (two decompositions with all points in
front): the one whose plane normal is closer to camera 1's optical axis is taken (the plane
is seen from its front, not edge-on), and ``ambiguous`` says the other one was possible too.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import EstimationError, InputError
from .covariance import DEGENERACY_THRESHOLD
from .homography import (calibration_share, coordinate_gradients, levenberg_marquardt,
                         noise_share, transfer_jacobian, transfer_residuals)
from .linalg import check_correspondences, homogeneous, rotation_axis, rotation_exp, rotation_log, skew
from .refine import tangent_basis


@dataclass(frozen=True)
class PlanarMotion:
    """Motion and plane from a homography, ``x2 = R @ x1 + T`` (camera 1 -> camera 2).

    R (3, 3); T (3,) unit direction; normal (3,) unit plane normal in camera 1, the plane
    ``normal . X1 = d > 0``; m (3,) = ||T|| normal / d; H (3, 3) = R + T m^T (X2 ~ H X1).
    depths (N, 2): ``(z'_i, z_i) / ||T||`` as MotionResult.depths.
    residuals (N, 4): transfer residuals (forward, backward), focal units;
    image_error: their RMS per coordinate, focal units.
    n_front: points in front of both cameras for the chosen decomposition.
    ambiguous: a second decomposition also had (within 1 %) as many points in front;
    alternative_R, alternative_T, alternative_normal: that one (None when not ambiguous).
    refined, iterations: whether Levenberg-Marquardt ran, and its iterations.
    """

    R: np.ndarray
    T: np.ndarray
    normal: np.ndarray
    m: np.ndarray
    H: np.ndarray
    depths: np.ndarray
    residuals: np.ndarray
    image_error: float
    n_front: int
    ambiguous: bool
    alternative_R: "np.ndarray | None"
    alternative_T: "np.ndarray | None"
    alternative_normal: "np.ndarray | None"
    refined: bool
    iterations: int

    @property
    def rotvec(self):
        """Rotation vector (3,), radians."""
        return rotation_log(self.R)


@dataclass(frozen=True)
class HomographyCovariance:
    """First-order covariances of a homography-based motion (PlanarMotion or RotationMotion).

    cov_p (P, P): of the refinement parameters (P = 8 planar, 3 rotation);
    cov_omega (3, 3): of the right rotation perturbation ``R_est = R exp([omega]_x)`` (as
    MotionCovariance.cov_omega); cov_T (3, 3) of T-hat, cov_normal (3, 3) of the unit normal
    (None for a pure rotation); rotvec (3,); condition: cond(J^T J) (large: unbounded).
    """

    cov_p: np.ndarray
    cov_omega: np.ndarray
    cov_T: "np.ndarray | None"
    cov_normal: "np.ndarray | None"
    rotvec: np.ndarray
    condition: float

    @property
    def rotation_std_deg(self):
        """Root of the expected squared rotation error angle, degrees: sqrt(trace Gamma_omega)."""
        return float(np.degrees(np.sqrt(np.trace(self.cov_omega))))

    @property
    def rotation_angle_std_deg(self):
        """Standard deviation of the rotation angle, degrees."""
        a = rotation_axis(self.rotvec)
        return float(np.degrees(np.sqrt(a @ self.cov_omega @ a)))

    @property
    def translation_direction_std_deg(self):
        """Standard deviation of the direction of T-hat, degrees; NaN for a pure rotation."""
        if self.cov_T is None:
            return float("nan")
        return float(np.degrees(np.sqrt(np.trace(self.cov_T))))

    @property
    def degenerate(self):
        """True when J^T J is numerically singular: the parameters are not determined."""
        return not self.condition <= 1e14

    @property
    def translation_uncertain(self):
        """True when T-hat's estimated error exceeds covariance.DEGENERACY_THRESHOLD (0.1 rad,
        the general configuration's rule): R may still be well determined (a short baseline)."""
        return bool(self.cov_T is not None and np.sqrt(np.trace(self.cov_T)) > DEGENERACY_THRESHOLD)

    @property
    def normal_std_deg(self):
        """Standard deviation of the plane normal's direction, degrees; NaN without a plane."""
        if self.cov_normal is None:
            return float("nan")
        return float(np.degrees(np.sqrt(np.trace(self.cov_normal))))


#: The other decomposition's plane facing both cameras at least this squarely (the cosine of
#: its normal's angle to each optical axis: 37 deg) leaves the choice undecided (undecided).
UNDECIDED_FACING = 0.8


def undecided(pm: "PlanarMotion") -> bool:
    """Two decompositions fit equally well (``ambiguous``) and the other's plane also faces
    both cameras squarely, so the rule that picked this one (the plane facing camera 1 most
    squarely) has nothing to go on.  Measured on 44 real chessboard pairs (bench/README.md,
    bench_planar_real.py): the rule picked wrongly on 2 of the 28 called planar, 3.6 and 11.9
    deg off, both with the other plane facing both cameras at 0.89 or more; of the right
    picks 1 has such an alternative."""
    if not pm.ambiguous:
        return False
    n = pm.alternative_normal
    return bool(min(n[2], (pm.alternative_R @ n)[2]) >= UNDECIDED_FACING)


def _depths(X1, H, m):
    s = X1 @ m
    return np.column_stack([(X1 @ H[2]) / s, 1.0 / s])


def decompose_homography(H: np.ndarray, x1_n: np.ndarray
                         ) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """Candidate (R, T-hat, m) of a calibrated homography H (3, 3), best first: those with
    (within 1 %) the most points x1_n (N, 2) in front of both cameras, among them the one
    whose plane faces camera 1 most squarely.  -> list of (n_front, R, T, m)."""
    import cv2
    X1 = homogeneous(x1_n)
    H = H / np.linalg.svd(H, compute_uv=False)[1]
    if np.median(X1 @ H[2]) < 0:
        H = -H
    _, Rs, ts, ns = cv2.decomposeHomographyMat(H, np.eye(3))
    out = []
    for R, t, n in zip(Rs, ts, ns):
        t, n = t.ravel(), n.ravel()
        tn = np.linalg.norm(t)
        if tn < 1e-12:
            continue
        T, m = t / tn, n * tn
        s = X1 @ m
        z2 = X1 @ (R + np.outer(T, m))[2]
        out.append((int(np.sum((s > 0) & (z2 > 0))), R, T, m))
    top = max((c[0] for c in out), default=0)
    out.sort(key=lambda c: (c[0] < 0.99 * top, -c[3][2] / np.linalg.norm(c[3])))
    return out


def _h_of(params):
    R, T, m = params
    return R + np.outer(T, m)


def _dh_of(params):
    R, T, m = params
    B = tangent_basis(T)
    return np.array([skew(e) @ R for e in np.eye(3)] + [np.outer(B[:, j], m) for j in range(2)]
                    + [np.outer(T, e) for e in np.eye(3)])


def _retract(params, p):
    R, T, m = params
    T = T + tangent_basis(T) @ p[3:5]
    return rotation_exp(p[:3]) @ R, T / np.linalg.norm(T), m + p[5:]


def planar_motion(x1_n: np.ndarray, x2_n: np.ndarray, H: np.ndarray, refine: bool = True,
                  max_iter: int = 50) -> PlanarMotion:
    """R, T-hat and the plane from a homography H (3, 3), ``X2 ~ H X1``, of the plane's
    correspondences x1_n, x2_n (N, 2) (calibrated; pass the homography's inliers).

    Raises InputError for bad input, EstimationError when no decomposition puts the points
    in front of both cameras (the points are not on a plane seen by both)."""
    x1, x2 = check_correspondences(x1_n, x2_n, min_points=4)
    H = np.asarray(H, float)
    if H.shape != (3, 3) or not np.isfinite(H).all():
        raise InputError(f"H must be a finite (3, 3) homography, got shape {H.shape}")
    X1, X2 = homogeneous(x1), homogeneous(x2)
    cands = decompose_homography(H, x1)
    if not cands or cands[0][0] < 0.5 * len(x1):
        raise EstimationError("no decomposition of the homography puts the plane in front of "
                              "both cameras; the points are not a plane seen from two views")
    best = cands[0]
    top = max(c[0] for c in cands)
    alt = next((c for c in cands[1:] if c[0] >= 0.99 * top), None)
    params, it = (best[1], best[2], best[3]), 0
    if refine:
        params, it, _ = levenberg_marquardt(X1, X2, params, _h_of, _dh_of, _retract, max_iter)
    R, T, m = params
    Hr = _h_of(params)
    r = transfer_residuals(X1, X2, Hr)
    depths = _depths(X1, Hr, m)
    return PlanarMotion(R=R, T=T, normal=m / np.linalg.norm(m), m=m, H=Hr, depths=depths,
                        residuals=r, image_error=float(np.sqrt(np.mean(r ** 2))),
                        n_front=int(np.sum((depths > 0).all(1))), ambiguous=alt is not None,
                        alternative_R=None if alt is None else alt[1],
                        alternative_T=None if alt is None else alt[2],
                        alternative_normal=None if alt is None else alt[3] / np.linalg.norm(alt[3]),
                        refined=bool(refine), iterations=it)


def planar_linearization(x1_n: np.ndarray, x2_n: np.ndarray,
                         motion: PlanarMotion) -> tuple[np.ndarray, np.ndarray]:
    """(J (N, 4, 8), G (N, 4, 4)): the transfer residuals' derivatives with respect to the
    8 refinement parameters and to the coordinates, at the refined PlanarMotion."""
    x1, x2 = check_correspondences(x1_n, x2_n, min_points=4)
    X1, X2 = homogeneous(x1), homogeneous(x2)
    J = transfer_jacobian(X1, X2, motion.H, _dh_of((motion.R, motion.T, motion.m)))
    return J, coordinate_gradients(X1, X2, motion.H)


def planar_parameter_covariance(motion: PlanarMotion, cov_p: np.ndarray,
                                condition: float) -> HomographyCovariance:
    """A covariance of the 8 refinement parameters (8, 8) as a HomographyCovariance."""
    B = tangent_basis(motion.T)
    P = (np.eye(3) - np.outer(motion.normal, motion.normal)) / np.linalg.norm(motion.m)
    return HomographyCovariance(cov_p=cov_p, cov_omega=motion.R.T @ cov_p[:3, :3] @ motion.R,
                                cov_T=B @ cov_p[3:5, 3:5] @ B.T,
                                cov_normal=P @ cov_p[5:, 5:] @ P.T, rotvec=motion.rotvec,
                                condition=float(condition))


def planar_covariance(x1_n: np.ndarray, x2_n: np.ndarray, motion: PlanarMotion,
                      sigma: float | None = None, cov1: np.ndarray | None = None,
                      cov2: np.ndarray | None = None) -> HomographyCovariance:
    """First-order covariance of a refined PlanarMotion (homography.py's sandwich, O(n)).

    Noise: one ``sigma`` (focal units) or cov1, cov2 (2, 2) or (N, 2, 2), focal units."""
    return planar_parameter_covariance(motion, *noise_share(*planar_linearization(x1_n, x2_n, motion), sigma, cov1, cov2))


def planar_calibration_covariance(x1_n: np.ndarray, x2_n: np.ndarray, motion: PlanarMotion,
                                  dx1_dk: np.ndarray, dx2_dk: np.ndarray,
                                  cov_k: np.ndarray) -> HomographyCovariance:
    """The calibration's share of a refined PlanarMotion's covariance,
    ``(dp/dk) cov_k (dp/dk)^T`` (homography.calibration_sensitivity, the implicit function
    theorem at the transfer-error optimum).  dx1_dk, dx2_dk (N, 2, m): d x_n / d k of each
    image (calibration.uncertainty.calibration_inputs); cov_k (m, m).  Independent of the
    image noise to first order: the two shares add."""
    return planar_parameter_covariance(motion, *calibration_share(*planar_linearization(x1_n, x2_n, motion), dx1_dk, dx2_dk,
                                                 cov_k))


def transfer_sigma(residuals: np.ndarray, n_params: int) -> float:
    """Noise std (focal units, per coordinate, equal in both images) from symmetric transfer
    residuals (N, 4): each direction's residual carries the noise of both images (variance
    2 sigma^2 per coordinate) and the fit costs n_params of the 2N coordinate pairs' freedom."""
    r = np.asarray(residuals, float)
    dof = max(2 * len(r) - n_params, 1)
    return float(np.sqrt(np.sum(r ** 2) / (4.0 * dof)))

"""The calibration's uncertainty carried into the motion (issue: error bars that hold on real
data).  The intrinsics k of a camera (fx, fy, cx, cy, then the distortion coefficients in
OpenCV's order: the order of ``cv2.calibrateCameraExtended``'s stdDeviationsIntrinsics) have
standard deviations (``twoview calib`` writes them; ``--calib-std`` supplies them); the
calibrated coordinates move with k by ``dx_n/dk``, and the refined motion by
``motion.refine.calibration_covariance``.  Both images share k when they share a calibration.
"""

import copy
from dataclasses import dataclass

import numpy as np

from .model import Calibration

#: Names of the intrinsics, in OpenCV's order.
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6",
                   "s1", "s2", "s3", "s4", "tau_x", "tau_y")


@dataclass(frozen=True)
class IntrinsicsStd:
    """Standard deviations of the intrinsics of camera 1 and 2 (None: unknown); shared: both
    images were taken with the one calibrated camera, so one set of intrinsics moves both."""

    std1: np.ndarray | None
    std2: np.ndarray | None
    shared: bool

    @property
    def known(self) -> bool:
        return self.std1 is not None and (self.shared or self.std2 is not None)

    def focal_rel_std(self, cal1: Calibration, cal2: Calibration) -> float:
        """The relative std of the focal length (fx, fy), the larger camera's; 0 unknown."""
        rel = [float(np.mean(np.asarray(std, float)[:2] / np.asarray(cal.focal_px, float)))
               for std, cal in ((self.std1, cal1), (self.std2, cal2)) if std is not None]
        return max(rel, default=0.0)


def intrinsics(cal: Calibration) -> np.ndarray:
    """k (4 + len(dist),): fx, fy, cx, cy, then the distortion coefficients."""
    K = cal.K
    return np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], np.ravel(cal.dist)])


def with_intrinsics(cal: Calibration, k: np.ndarray) -> Calibration:
    """The same camera (same ``model``: pinhole or fisheye) with intrinsics k (see
    :func:`intrinsics`)."""
    from dataclasses import replace
    return replace(cal, **_fields(cal, k))


def _fields(cal: Calibration, k: np.ndarray) -> dict:
    """{"K": (3, 3), "dist": (len(k) - 4,)} of intrinsics k, with cal's skew entry."""
    return {"K": np.array([[k[0], cal.K[0, 1], k[2]], [0.0, k[1], k[3]], [0.0, 0.0, 1.0]]),
            "dist": np.asarray(k[4:], float)}


def _step(cal: Calibration, k: np.ndarray) -> Calibration:
    """:func:`with_intrinsics` without the constructor's checks of the whole lens (a grid
    undistorted and re-distorted, ~1 ms): for the finite-difference steps (1e-4 of a focal
    length, 1e-6 of a coefficient) of a calibration that passed them; its ``undistort`` still
    checks every point's round trip."""
    step = copy.copy(cal)
    for name, value in _fields(cal, k).items():
        object.__setattr__(step, name, value)
    return step


def undistort_jacobian(cal: Calibration, x_px: np.ndarray, m: int,
                       x_n: np.ndarray | None = None) -> np.ndarray:
    """d x_n / d k (N, 2, m) of ``cal.undistort`` at pixels x_px (N, 2) for the first m
    intrinsics: analytic for fx, fy, cx, cy of a pinhole without distortion (x_n: the undistorted
    points when the caller has them), else central differences (2 m undistortions of N points;
    a fisheye with k1..k4 = 0 is equidistant, not a pinhole, so it takes the differences)."""
    k0 = intrinsics(cal)
    d = np.zeros((len(x_px), 2, m))
    if m <= 4 and not np.any(cal.dist) and cal.model == "pinhole":
        x_n = cal.undistort(x_px) if x_n is None else x_n
        fx, fy = k0[0], k0[1]
        cols = [(0, -x_n[:, 0] / fx), (1, -x_n[:, 1] / fy),
                (0, np.full(len(x_n), -1 / fx)), (1, np.full(len(x_n), -1 / fy))]
        for j in range(m):
            d[:, cols[j][0], j] = cols[j][1]
        return d
    for j in range(m):
        h = 1e-4 * max(abs(k0[j]), 1.0) if j < 4 else 1e-6
        kp, km = k0.copy(), k0.copy()
        kp[j] += h
        km[j] -= h
        d[:, :, j] = (_step(cal, kp).undistort(x_px) - _step(cal, km).undistort(x_px)) / (2 * h)
    return d


def calibration_inputs(cal1: Calibration, cal2: Calibration, std1: np.ndarray,
                       std2: np.ndarray | None, x1_px: np.ndarray, x2_px: np.ndarray,
                       x1_n: np.ndarray | None = None, x2_n: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dx1_dk (N, 2, m), dx2_dk (N, 2, m), cov_k (m, m)) for calibration_covariance.

    std1: standard deviations of camera 1's intrinsics (any leading part of them; the rest are
    taken as exact); std2: camera 2's, or None when both images share camera 1's calibration
    (then one k moves both).
    """
    m1 = min(len(std1), len(intrinsics(cal1)))
    d1 = undistort_jacobian(cal1, x1_px, m1, x1_n)
    if std2 is None:
        d2 = undistort_jacobian(cal2, x2_px, m1, x2_n)
        return d1, d2, np.diag(np.asarray(std1[:m1], float) ** 2)
    m2 = min(len(std2), len(intrinsics(cal2)))
    d2 = undistort_jacobian(cal2, x2_px, m2, x2_n)
    n = len(x1_px)
    D1, D2 = np.zeros((n, 2, m1 + m2)), np.zeros((len(x2_px), 2, m1 + m2))
    D1[:, :, :m1], D2[:, :, m1:] = d1, d2
    var = np.concatenate([np.asarray(std1[:m1], float), np.asarray(std2[:m2], float)]) ** 2
    return D1, D2, np.diag(var)

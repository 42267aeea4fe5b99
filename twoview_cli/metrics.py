"""Every error metric in one place: the relative errors of Weng et al. (1989), Section V (tests
and simulate share them), and the angular errors in degrees that reports and batch use.

"Relative error of a matrix, or a vector, is defined by the norm of the error matrix, or
vector, divided by the Euclidean norm of the correct matrix, or vector" (Sec. V):

* E: ``||E_est - E|| / ||E||`` with the sign of E_est chosen to agree (E is defined up to sign);
* T-hat: ``||T_est - T/|T| ||`` (unit vectors, so also the relative error);
* R: ``||R_est - R|| / sqrt(3)`` (||R|| = sqrt 3);
* relative depths: ``||D_est - D|| / ||D||`` over the (N, 2) matrix of ``(z'_i, z_i) / ||T||``;
* rotation axis: ``||n_est - n||`` (unit vectors); rotation angle: ``|theta_est - theta| / theta``.
"""

import numpy as np

from .motion.linalg import rotation_axis, rotation_log


def rel_err_E(E_est: np.ndarray, E_true: np.ndarray) -> float:
    """Relative error of E (3, 3) up to the sign the maths leaves free: ``||E - E_true|| / ||E_true||``."""
    s = 1.0 if np.sum(E_est * E_true) >= 0 else -1.0
    return float(np.linalg.norm(s * E_est - E_true) / np.linalg.norm(E_true))


def rel_err_T(T_est: np.ndarray | None, T_true: np.ndarray) -> float:
    """``||T_est - T_true / ||T_true|| ||`` for a unit T_est (3,); NaN when T_est is None."""
    if T_est is None:
        return float("nan")
    return float(np.linalg.norm(T_est - np.asarray(T_true) / np.linalg.norm(T_true)))


def rel_err_R(R_est: np.ndarray, R_true: np.ndarray) -> float:
    """``||R_est - R_true|| / sqrt(3)`` for (3, 3) matrices."""
    return float(np.linalg.norm(R_est - R_true) / np.sqrt(3.0))


def rel_err_depths(depths_est: np.ndarray | None, depths_true: np.ndarray) -> float:
    """``||D_est - D|| / ||D||`` over (N, 2) relative depths; NaN when D_est is None."""
    if depths_est is None:
        return float("nan")
    return float(np.linalg.norm(depths_est - depths_true) / np.linalg.norm(depths_true))


def axis_angle(R: np.ndarray) -> tuple[np.ndarray, float]:
    """Rotation axis (3,) and angle (radians) of a rotation matrix R (3, 3), angle in [0, pi].

    Axis (0, 0, 1) by convention for a null rotation (linalg.rotation_log, robust at every angle).
    """
    r = rotation_log(R)
    return rotation_axis(r), float(np.linalg.norm(r))


def rel_err_axis_angle(R_est: np.ndarray, R_true: np.ndarray) -> tuple[float, float]:
    """(axis error ``||n_est - n||``, angle error ``|theta_est - theta| / theta``) of Fig. 14.

    The angle error is NaN for a null true rotation.
    """
    n_e, th_e = axis_angle(R_est)
    n_t, th_t = axis_angle(R_true)
    return (float(np.linalg.norm(n_e - n_t)),
            float(abs(th_e - th_t) / th_t) if th_t > 0 else float("nan"))


def rotation_angle(R: np.ndarray) -> float:
    """Angle (radians, [0, pi]) of a rotation matrix R (3, 3) as
    ``atan2(||R - R^T||_F / (2 sqrt 2), (trace R - 1) / 2)``: sin and cos of the angle, so
    neither end rounds (arccos of the trace loses every angle below ~1e-8 rad)."""
    R = np.asarray(R, float)
    s = np.linalg.norm(R - R.T) / (2.0 * np.sqrt(2.0))
    return float(np.arctan2(s, 0.5 * (np.trace(R) - 1.0)))


def rotation_error_deg(R_est: np.ndarray, R_gt: np.ndarray) -> float:
    """Angle of ``R_est R_gt^T`` in degrees (rotation_angle); R_est, R_gt (3, 3)."""
    return float(np.degrees(rotation_angle(R_est @ np.asarray(R_gt, float).T)))


def translation_error_deg(T_est: np.ndarray, T_gt: np.ndarray) -> float:
    """Angle between two translation directions (3,) in degrees, ``atan2(|a x b|, a . b)``
    (exact at every angle, unlike arccos of the dot product near 0 and 180 degrees)."""
    a, b = np.asarray(T_est, float), np.asarray(T_gt, float)
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b)))

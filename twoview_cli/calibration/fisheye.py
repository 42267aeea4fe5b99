"""The fisheye lens model (OpenCV's ``cv2.fisheye``, Kannala & Brandt 2006's polynomial in the
angle), for ``Calibration(model="fisheye")`` and ``twoview calib --model fisheye``.

A camera-frame point (X, Y, Z) is seen at the angle theta = atan(r), r = |(X, Y)| / Z, from the
axis; the lens maps it to the distorted angle

    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)

and the pixel is u = fx theta_d / r X / Z + cx, v = fy theta_d / r Y / Z + cy (no skew).  With
k1..k4 = 0 the lens is equidistant (theta_d = theta), not a pinhole.  Calibrated coordinates
``_n`` are the pinhole ones, (X / Z, Y / Z), as for the pinhole model, so every later stage
takes them unchanged.  Functions here are pure numpy / OpenCV on K (3, 3) and D (4,).
"""

import numpy as np

N_COEFFS = 4
NAMES = ("k1", "k2", "k3", "k4")
_CRITERIA = (3, 100, 1e-12)    # cv2.TERM_CRITERIA_COUNT + EPS: Newton on theta to 1e-12 rad


def undistort_points(x_px: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) -> calibrated coordinates ``_n`` (N, 2) (``cv2.fisheye.undistortPoints``,
    iterated to convergence).  Points it cannot invert come back far off (OpenCV marks them
    -1e6) or non-finite; the caller checks the round trip with :func:`distort_points`."""
    import cv2
    x = np.ascontiguousarray(x_px, dtype=np.float64).reshape(-1, 1, 2)
    return cv2.fisheye.undistortPoints(x, K, np.asarray(D, np.float64), criteria=_CRITERIA
                                       ).reshape(-1, 2)


def distort_points(x_n: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Calibrated coordinates ``_n`` (N, 2) -> pixels (N, 2) (``cv2.fisheye.distortPoints``)."""
    import cv2
    x = np.ascontiguousarray(x_n, dtype=np.float64).reshape(-1, 1, 2)
    return cv2.fisheye.distortPoints(x, K, np.asarray(D, np.float64)).reshape(-1, 2)


def angle_ratio(x_px: np.ndarray, x_n: np.ndarray, K: np.ndarray) -> np.ndarray:
    """theta_d / theta (N,) at pixels x_px (N, 2) whose calibrated coordinates are x_n (N, 2):
    how much the lens compresses (< 1) or stretches (> 1) the angle off the axis; NaN on the
    axis.  The fisheye counterpart of the pinhole model's distorted / undistorted radius."""
    theta_d = np.hypot((x_px[:, 0] - K[0, 2]) / K[0, 0], (x_px[:, 1] - K[1, 2]) / K[1, 1])
    theta = np.arctan(np.hypot(x_n[:, 0], x_n[:, 1]))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((theta > 1e-9) & (theta_d > 1e-9), theta_d / theta, np.nan)


def angle_problem(K: np.ndarray, D: np.ndarray, width: int, height: int,
                  max_theta: float) -> str | None:
    """Why the lens cannot be inverted over the image, or None: theta_d(theta) must rise
    monotonically from 0 until it reaches the image corners' theta_d, and reach it before
    max_theta (rad, below pi/2: the calibrated coordinates tan(theta) need the ray in front)."""
    theta = np.linspace(0.0, max_theta, 4001)
    t2 = theta ** 2
    theta_d = theta * (1 + t2 * (D[0] + t2 * (D[1] + t2 * (D[2] + t2 * D[3]))))
    cu = np.array([-0.5, width - 0.5]) - K[0, 2]
    cv = np.array([-0.5, height - 0.5]) - K[1, 2]
    need = np.hypot(np.abs(cu).max() / K[0, 0], np.abs(cv).max() / K[1, 1])
    falls = np.flatnonzero(np.diff(theta_d) <= 0)
    reach = np.flatnonzero(theta_d >= need)
    if falls.size and (not reach.size or falls[0] < reach[0]):
        return (f"folds the image over: theta_d stops rising at {np.degrees(theta[falls[0]]):.0f} "
                f"deg off the axis, before the image corners (theta_d = {need:.3g} rad)")
    if not reach.size:
        return (f"puts the image corners (theta_d = {need:.3g} rad) beyond "
                f"{np.degrees(max_theta):.0f} deg off the axis; check the focal length and k1..k4")
    return None


def _views(objpts, imgpts):
    obj = [np.ascontiguousarray(o, np.float64).reshape(-1, 1, 3) for o in objpts]
    img = [np.ascontiguousarray(i, np.float64).reshape(-1, 1, 2) for i in imgpts]
    return obj, img


def intrinsics_std(objpts, imgpts, K: np.ndarray, D: np.ndarray, rvecs, tvecs):
    """Standard deviations (8,) of fx, fy, cx, cy, k1..k4 and the residuals of each view.

    Gauss-Newton covariance of the reprojection least squares, as cv2.calibrateCameraExtended
    gives it for the pinhole model: sigma^2 (J^T J)^-1 with sigma^2 = sum r^2 / (2N - p), the
    per-view pose (6 parameters each) eliminated by its Schur complement (the normal matrix is
    block-arrow shaped; no (p, p) dense inverse).  J from ``cv2.fisheye.projectPoints``
    (columns fx, fy, cx, cy, k1..k4, rvec, tvec, skew).

    Returns (std (8,), residuals: list of (N_i, 2) arrays, observed - projected, in px)."""
    import cv2
    obj, img = _views(objpts, imgpts)
    S = np.zeros((8, 8))
    sse, n_obs, res = 0.0, 0, []
    for o, i, r, t in zip(obj, img, rvecs, tvecs):
        proj, J = cv2.fisheye.projectPoints(o, np.ravel(r), np.ravel(t), K, D)
        e = i.reshape(-1, 2) - proj.reshape(-1, 2)
        res.append(e)
        sse += float((e ** 2).sum())
        n_obs += e.size
        Ji, Je = J[:, 0:8], J[:, 8:14]
        W = Ji.T @ Je
        S += Ji.T @ Ji - W @ np.linalg.solve(Je.T @ Je, W.T)
    dof = n_obs - 8 - 6 * len(obj)
    sigma2 = sse / dof if dof > 0 else np.nan
    cov = sigma2 * np.linalg.inv(S)
    return np.sqrt(np.clip(np.diag(cov), 0, None)), res


def calibrate(objpts, imgpts, size: tuple):
    """``cv2.fisheye.calibrate`` (skew fixed at 0, extrinsics recomputed each iteration).

    objpts: per view (N_i, 3) board points; imgpts: per view (N_i, 2) pixels; size (w, h).
    Returns (rms px, K (3, 3), D (4,), std (8,) of fx, fy, cx, cy, k1..k4, per-view RMS (M,)).
    Raises cv2.error when OpenCV's calibration fails (the caller words it)."""
    import cv2
    obj, img = _views(objpts, imgpts)
    flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    _, K, D, rvecs, tvecs = cv2.fisheye.calibrate(obj, img, tuple(int(s) for s in size), None,
                                                  None, flags=flags, criteria=crit)
    D = np.ravel(D).astype(np.float64)
    std, res = intrinsics_std(obj, img, K, D, rvecs, tvecs)
    all_res = np.concatenate(res)
    rms = float(np.sqrt((all_res ** 2).sum(1).mean()))
    per_view = np.array([np.sqrt((e ** 2).sum(1).mean()) for e in res])
    return rms, K, D, std, per_view

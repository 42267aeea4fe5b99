"""The focal length that makes a homography a rotation (self-calibration from the infinite
homography; Hartley 1997, "Self-calibration of stationary cameras"; Hartley & Zisserman
2004, Sec. 19.6).

A camera that only rotates maps pixels by the infinite homography ``H_px = K R K^-1``.  With
a calibration K0 whose focal length f0 is wrong but whose principal point and aspect are
right, the calibrated coordinates are ``x_n = K0^-1 u = g x``, x the true ones and
``g = f / f0``, so the calibrated homography the pipeline fits is

    H = G R G^-1,   G = diag(g, g, 1),                                       (1)

no longer a rotation: its singular values spread.  From (1) and R R^T = I,

    H (G G^T) H^T = G G^T,   G G^T = diag(a, a, 1),  a = g^2,                 (2)

(the image of the absolute conic's dual is fixed by H, H&Z (19.7)) for H scaled to det 1.
With h_k the columns of H, (2) is linear in a:

    a (h_1 h_1^T + h_2 h_2^T - diag(1, 1, 0)) = diag(0, 0, 1) - h_3 h_3^T,    (3)

six equations in one unknown, solved in the Frobenius least-squares sense.  A rotation about
the optical axis leaves both sides of (3) zero: the focal length is then not determined.
"""

import numpy as np

from .homography import nearest_rotation, project, rotation_from_bearings
from .linalg import homogeneous, rotation_log


def rotation_spread(H: np.ndarray) -> float:
    """s1 / s3 - 1 of the singular values of H (3, 3): 0 for a scaled rotation."""
    s = np.linalg.svd(np.asarray(H, float), compute_uv=False)
    return float(s[0] / s[-1] - 1.0)


def focal_scale_for_rotation(H: np.ndarray, min_conditioning: float = 1e-6) -> float:
    """g = f / f0 with which the calibrated homography H (3, 3) (``X2 ~ H X1`` in the
    coordinates of a calibration of focal f0) is ``G R G^-1`` (eqs. (1)-(3)).  -> g > 0, or
    NaN when (3) does not determine it (a rotation about the optical axis: ||lhs|| below
    min_conditioning) or gives a <= 0 (no focal length makes H a rotation)."""
    H = np.asarray(H, float)
    d = np.linalg.det(H)
    if not np.isfinite(d) or d == 0:
        return float("nan")
    H = H / np.cbrt(d)                       # det 1 (cbrt keeps the sign right)
    h1, h2, h3 = H[:, 0], H[:, 1], H[:, 2]
    A = np.outer(h1, h1) + np.outer(h2, h2) - np.diag([1.0, 1.0, 0.0])
    B = np.diag([0.0, 0.0, 1.0]) - np.outer(h3, h3)
    den = float(np.sum(A * A))
    if den < min_conditioning ** 2:
        return float("nan")
    a = float(np.sum(A * B)) / den
    return float(np.sqrt(a)) if a > 0 else float("nan")


def rescaled(H: np.ndarray, g: float) -> np.ndarray:
    """H (3, 3) in the coordinates of focal g f0: ``G^-1 H G`` (eq. (1)), G = diag(g, g, 1)."""
    G = np.diag([g, g, 1.0])
    return np.linalg.inv(G) @ np.asarray(H, float) @ G


def homography_parallax(x1_n: np.ndarray, H: np.ndarray, focal_px: float) -> float:
    """Median |pi(H x1) - pi(R_b x1)| in pixels over x1_n (N, 2), R_b the least-squares
    rotation of the rays x1 -> H x1 (zero for H = R; configuration.py's parallax).  -> float."""
    Hx = project(homogeneous(x1_n), H)
    Rb = rotation_from_bearings(x1_n, Hx)
    return float(np.median(np.linalg.norm(Hx - project(homogeneous(x1_n), Rb), axis=1)) * focal_px)


def focal_for_rotation(x1_n: np.ndarray, H: np.ndarray, focal_px: float
                       ) -> tuple[float, float, float]:
    """The focal length (px) that makes the calibrated homography H (3, 3) a rotation
    (eqs. (1)-(3)), the homography parallax (px) of the points x1_n (N, 2) in
    that focal's coordinates, and H's singular-value spread under the calibration.
    -> (focal_px or NaN, parallax_px or NaN, spread)."""
    spread = rotation_spread(H)
    g = focal_scale_for_rotation(H)
    if not np.isfinite(g) or not len(x1_n):
        return float("nan"), float("nan"), spread
    return float(g * focal_px), homography_parallax(x1_n / g, rescaled(H, g), g * focal_px), spread


def off_axis_rotation_deg(H: np.ndarray, g: float) -> float:
    """Angle (degrees) of the rotation nearest to ``G^-1 H G`` (eq. (1)) about axes
    perpendicular to the optical axis: the part of the rotation that determines g."""
    M = rescaled(H, g)
    w = rotation_log(nearest_rotation(M / np.cbrt(np.linalg.det(M))))
    return float(np.degrees(np.hypot(w[0], w[1])))

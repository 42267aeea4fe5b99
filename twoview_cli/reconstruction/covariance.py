"""Each camera's pose covariance from the final model: one more bundle adjustment of the model
with pycolmap (squared reprojection errors, intrinsics constant, gauge fixed by three points),
then ``pycolmap.estimate_ba_covariance`` (the inverse of the Schur complement of the points,
Ceres' covariance of the normal equations), scaled by the residuals' variance.

COLMAP's covariance is for unit pixel noise; sigma^2 = sum r^2 / (2 n_obs - n_params) from
the adjusted model's residuals (n_params = 6 per camera + 3 per point - 7 for the gauge), times
``inflation``: the flow's errors are spatially correlated, which independent residuals cannot
show; the pairs measure the factor on their own residuals (noise.correlation_inflation) and the
model takes their median (measured against COLMAP's own SIFT model: bench/README.md).
Rotation first: a pose's tangent vector is [omega (3,), dt (3,)], ``R = exp([omega]_x) R_hat``,
``t = t_hat + dt``.  COLMAP's blocks are in the tangent of Ceres' quaternion manifold,
``q = exp(delta) q_hat`` with the quaternion's half angle: omega = 2 delta, so the rotation rows
and columns are doubled here (checked by Monte Carlo in tests/test_reconstruction.py).
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import EstimationError

if TYPE_CHECKING:
    import pycolmap


@dataclass(frozen=True)
class ModelCovariance:
    """cov[image_id] (6, 6): [rotation, translation] of ``cam_from_world`` (rad^2, world
    units^2), already multiplied by ``inflation * sigma_px**2``; sigma_px: the reprojection
    residuals' std (pixels); relative(rec, i, j) -> (3, 3) of the rotation of cam_j_from_cam_i."""

    cov: dict[int, np.ndarray]
    sigma_px: float
    n_residuals: int
    _raw: object
    inflation: float = 1.0

    def relative6(self, rec: "pycolmap.Reconstruction", i: int, j: int) -> np.ndarray | None:
        """(6, 6) covariance of cam_j_from_cam_i, [omega, dt] as cov (COLMAP's
        get_cam2_cov_from_cam1, half angle doubled), or None."""
        c = self._raw.get_cam2_cov_from_cam1(i, rec.image(i).cam_from_world(), j,
                                             rec.image(j).cam_from_world())
        if c is None or np.shape(c) != (6, 6):
            return None
        S = np.diag([2.0, 2.0, 2.0, 1.0, 1.0, 1.0])
        return S @ np.asarray(c, float) @ S * self.inflation * self.sigma_px ** 2

    def relative(self, rec: "pycolmap.Reconstruction", i: int, j: int) -> np.ndarray | None:
        """(3, 3) covariance of the rotation of cam_j_from_cam_i, R_ij = R_j R_i^T (left
        perturbation, omega = 2 delta as above; COLMAP's get_cam2_cov_from_cam1), or None."""
        c = self._raw.get_cam2_cov_from_cam1(i, rec.image(i).cam_from_world(), j,
                                             rec.image(j).cam_from_world())
        if c is None:
            return None
        return 4.0 * np.asarray(c, float)[:3, :3] * self.inflation * self.sigma_px ** 2


def residual_sigma(rec: "pycolmap.Reconstruction") -> tuple[float, int]:
    """(std of the reprojection residuals in pixels, number of scalar residuals)."""
    sq, n = 0.0, 0
    for iid in rec.reg_image_ids():
        im = rec.image(iid)
        pts2 = [p for p in im.points2D if p.has_point3D()]
        if not pts2:
            continue
        X = np.array([rec.point3D(p.point3D_id).xyz for p in pts2])
        x = np.array([p.xy for p in pts2])
        proj = im.camera.img_from_cam(im.cam_from_world() * X, check_cheirality=False)
        sq += float(((proj - x) ** 2).sum())
        n += 2 * len(pts2)
    dof = n - (6 * rec.num_reg_images() + 3 * rec.num_points3D() - 7)
    if dof <= 0:
        raise EstimationError("the model has fewer observations than parameters: no covariance")
    return float(np.sqrt(sq / dof)), n


def model_covariance(rec: "pycolmap.Reconstruction", inflation: float = 1.0) -> ModelCovariance:
    """Adjust ``rec`` in place (trivial loss, intrinsics constant, three-point gauge) and
    estimate every registered camera's pose covariance, times ``inflation`` (>= 1, see above).
    Raises EstimationError when COLMAP cannot (a singular problem)."""
    import pycolmap
    config = pycolmap.BundleAdjustmentConfig()
    for iid in rec.reg_image_ids():
        config.add_image(iid)
    for cid in rec.cameras:
        config.set_constant_cam_intrinsics(cid)
    config.fix_gauge(pycolmap.BundleAdjustmentGauge.THREE_POINTS)
    opts = pycolmap.BundleAdjustmentOptions()
    opts.refine_focal_length = opts.refine_principal_point = opts.refine_extra_params = False
    opts.ceres.loss_function_type = pycolmap.LossFunctionType.TRIVIAL
    opts.print_summary = False
    adjuster = pycolmap.create_default_ceres_bundle_adjuster(opts, config, rec)
    adjuster.solve()
    raw = pycolmap.estimate_ba_covariance(
        pycolmap.BACovarianceOptions(params=pycolmap.BACovarianceOptionsParams.POSES), rec, adjuster)
    if raw is None:
        raise EstimationError("COLMAP could not estimate the model's covariance (singular problem)")
    sigma, n = residual_sigma(rec)
    cov, S = {}, np.diag([2.0, 2.0, 2.0, 1.0, 1.0, 1.0])       # quaternion half angle -> omega
    for iid in rec.reg_image_ids():
        c = raw.get_cam_cov_from_world(iid)
        if c is not None and np.shape(c) == (6, 6):
            cov[iid] = S @ np.asarray(c, float) @ S * inflation * sigma ** 2
    return ModelCovariance(cov=cov, sigma_px=sigma, n_residuals=n, _raw=raw, inflation=inflation)

"""A model's poses against ground truth: a similarity alignment of the camera centres
(Umeyama 1991), the centre errors as a fraction of the camera spread, the relative-rotation
error of every image pair, and each camera's error against its own covariance (2 sigma)."""

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..closure import chi2_3_quantile
from ..ground_truth import GroundTruth
from ..metrics import rotation_angle, rotation_error_deg, translation_error_deg
from ..motion.linalg import rotation_log

#: Poses {image name: (R (3, 3), t (3,))}, world to camera ``x_cam = R x_world + t``.
Poses = Mapping[str, tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Similarity:
    """x_gt = scale * R @ x_model + t."""

    scale: float
    R: np.ndarray
    t: np.ndarray


@dataclass(frozen=True)
class PoseErrors:
    """names: the images compared (in the model and the ground truth); centre_error (C,):
    |aligned centre - true centre| over ``spread`` (mean distance of the true centres from
    their centroid); rotation_error_deg (C,): angle of R_world_model-aligned vs true;
    relative_rotation_deg (P,): angle of R_j R_i^T against the truth's, every pair i < j."""

    names: tuple[str, ...]
    alignment: Similarity
    spread: float
    centre_error: np.ndarray
    rotation_error_deg: np.ndarray
    relative_rotation_deg: np.ndarray


def umeyama(src: np.ndarray, dst: np.ndarray) -> Similarity:
    """Least-squares similarity dst ~ s R src + t of points src, dst (N, 3), N >= 3 (Umeyama,
    IEEE PAMI 13(4), 1991, eqs. (40)-(42))."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    U, S, Vt = np.linalg.svd(b.T @ a / len(src))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U) * np.linalg.det(Vt))])
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / ((a ** 2).sum() / len(src)))
    return Similarity(scale=s, R=R, t=mu_d - s * R @ mu_s)


def centre(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Camera centre -R^T t (3,) of a world-to-camera pose."""
    return -R.T @ t


def pose_errors(model: Poses, gt: GroundTruth) -> PoseErrors:
    """Errors of the model's poses against ground truth (images in both, at least 3)."""
    names = tuple(n for n in model if n in gt)
    ce = np.array([centre(*model[n]) for n in names])
    cg = np.array([centre(gt[n][1], gt[n][2]) for n in names])
    sim = umeyama(ce, cg)
    spread = float(np.linalg.norm(cg - cg.mean(0), axis=1).mean())
    err = np.linalg.norm((sim.scale * (sim.R @ ce.T)).T + sim.t - cg, axis=1) / spread
    rot = np.array([rotation_error_deg(model[n][0] @ sim.R.T, gt[n][1]) for n in names])
    rel = [rotation_error_deg(model[b][0] @ model[a][0].T, gt[b][1] @ gt[a][1].T)
           for i, a in enumerate(names) for b in names[i + 1:]]
    return PoseErrors(names=names, alignment=sim, spread=spread, centre_error=err,
                      rotation_error_deg=rot, relative_rotation_deg=np.asarray(rel))


def relative_pose_mahalanobis2(Ra: np.ndarray, Rb: np.ndarray, R_ref: np.ndarray,
                               cov: np.ndarray) -> float:
    """Squared Mahalanobis distance of the relative rotation R_b R_a^T against R_ref (3, 3),
    for cov (3, 3) of its rotation's tangent vector ``log(R_est R_ref^T)``."""
    w = rotation_log(Rb @ Ra.T @ R_ref.T)
    return float(w @ np.linalg.solve(cov, w))


def within_2sigma_3dof(d2: np.ndarray) -> float:
    """Fraction of squared Mahalanobis distances (3 dof) inside the 95.45% region (2 sigma)."""
    d2 = np.asarray(d2, float)
    return float(np.mean(d2 <= chi2_3_quantile(0.9545))) if len(d2) else float("nan")


def model_poses(rec) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{image name: (R (3, 3), t (3,))} world to camera of a pycolmap.Reconstruction."""
    out = {}
    for iid in rec.reg_image_ids():
        M = np.asarray(rec.image(iid).cam_from_world().matrix(), float)
        out[rec.image(iid).name] = (M[:, :3], M[:, 3])
    return out


def evaluate_model(rec, cov, gt: GroundTruth) -> dict | None:
    """model.json's "ground_truth": the centre errors (% of the camera spread), the median
    relative-rotation error over all image pairs, and the fraction of consecutive images'
    relative rotations within 2 sigma of the model's covariance (cov: ModelCovariance or None).
    None when fewer than 3 registered images have ground truth."""
    poses = model_poses(rec)
    poses = {n: poses[n] for n in sorted(poses) if n in gt}
    if len(poses) < 3:
        return None
    e = pose_errors(poses, gt)
    out = {"images": len(e.names), "spread": e.spread,
           "centre_error_percent": (100 * e.centre_error).tolist(),
           "max_centre_error_percent": float(100 * e.centre_error.max()),
           "median_relative_rotation_deg": float(np.median(e.relative_rotation_deg)),
           "consecutive_within_2sigma": None}
    if cov is not None:
        ids = {rec.image(i).name: i for i in rec.reg_image_ids()}
        d2 = []
        for a, b in zip(e.names, e.names[1:]):
            c = cov.relative(rec, ids[a], ids[b])
            if c is not None:
                d2.append(relative_pose_mahalanobis2(poses[a][0], poses[b][0],
                                                     gt[b][1] @ gt[a][1].T, c[:3, :3]))
        d2 = [v for v in d2 if np.isfinite(v) and v >= 0]        # JSON has no NaN
        out["consecutive_within_2sigma"] = within_2sigma_3dof(d2) if d2 else None
        out["consecutive_mahalanobis"] = np.sqrt(d2).tolist()
    return out


def pair_consistency(rec, cov, pairs) -> dict | None:
    """model.json's "pairs_vs_model": each pair's own rotation against the model's, a check
    without ground truth.  z = log(R_model R_pair^T) (left perturbation, both cam2_from_cam1);
    the pair's data are part of the model's, so (Hausman 1978) Var(z) = C_pair - C_model for
    an efficient model; C_pair alone where that difference is not positive definite.  ->
    {"pairs", "within_2sigma" (3-dof chi^2, 95.45%), "median_mahalanobis"} or None."""
    ids = {rec.image(i).name: i for i in rec.reg_image_ids()}
    poses = model_poses(rec)
    d2 = []
    for p in pairs:
        if p.cov_omega is None or p.image1 not in ids or p.image2 not in ids:
            continue
        Ra, Rb = poses[p.image1][0], poses[p.image2][0]
        C = p.R @ p.cov_omega @ p.R.T            # right perturbation of the pair -> left
        c_model = None if cov is None else cov.relative(rec, ids[p.image1], ids[p.image2])
        if c_model is not None and np.linalg.eigvalsh(C - c_model[:3, :3]).min() > 0:
            C = C - c_model[:3, :3]
        d2.append(relative_pose_mahalanobis2(Ra, Rb, p.R, C))
    d2 = [v for v in d2 if np.isfinite(v) and v >= 0]
    if not d2:
        return None
    return {"pairs": len(d2), "within_2sigma": within_2sigma_3dof(d2),
            "median_mahalanobis": float(np.median(np.sqrt(d2)))}


#: A pair contradicts a model when its rotation or translation direction is more than this
#: many of its own std from the model's (measured on right models, fountain-P11, the masked
#: fountain, the turntable box: at most 3.1 (R) and 4.4 (T-hat); bench/README.md).
CONTRADICTION_Z = 10.0


def contradictions(rec, pairs) -> list[dict]:
    """The pairs whose own motion the model contradicts: the angle between the model's
    relative rotation (translation direction) and the pair's over the pair's std,
    sqrt(trace cov), above CONTRADICTION_Z.  -> [{"pair", "rotation_z", "translation_z"}]."""
    poses, out = model_poses(rec), []
    for p in pairs:
        if p.image1 not in poses or p.image2 not in poses or p.cov_omega is None:
            continue
        (Ra, ta), (Rb, tb) = poses[p.image1], poses[p.image2]
        R = Rb @ Ra.T
        t = tb - R @ ta
        zr = rotation_angle(R @ p.R.T) / np.sqrt(np.trace(p.cov_omega))
        zt = float("nan")
        if p.cov_T is not None and np.linalg.norm(t) > 0:
            zt = np.radians(translation_error_deg(p.T, t)) / np.sqrt(np.trace(p.cov_T))
        if zr > CONTRADICTION_Z or zt > CONTRADICTION_Z:
            out.append({"pair": f"{Path(p.image1).stem}__{Path(p.image2).stem}",
                        "rotation_z": float(zr), "translation_z": float(zt)})
    return out

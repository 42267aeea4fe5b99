"""Triplet closure on fountain-P11: for views (i, i+1, i+2) the rotation error
delta = log(R02^T R12 R01) does not involve the ground truth; with right perturbations
R_est = R exp([w]_x) its first-order covariance is C02 + R01^T C12 R01 + C01, so
z^2 = delta^T C^-1 delta should follow chi^2(3) when the error bars are honest.
Isotropic noise and the structure-tensor shapes use the same sigma estimator (Sampson
residuals over their predicted unit-sigma variances, n - 5 degrees of freedom)."""

import numpy as np

from twoview_cli.calibration import Calibration, load_image
from twoview_cli.correspondences import essential_inliers, find_correspondences
from twoview_cli.ground_truth import load_ground_truth
from twoview_cli.motion import estimate_motion
from twoview_cli.motion.linalg import homogeneous, rotation_log, skew
from twoview_cli.motion.refine import (coordinate_gradients, refine_motion, residual_jacobian,
                                       sampson_residuals)


def pair_motion(g1, g2, cal, model):
    c = find_correspondences(g1, g2, grid=(40, 30))
    idx = np.flatnonzero(c.keep)
    x1, x2 = cal.undistort(c.x1_px[idx]), cal.undistort(c.x2_px[idx])
    f = np.mean(cal.focal_px)
    inl = essential_inliers(x1, x2, 1.0 / f)
    x1, x2, idx = x1[inl], x2[inl], idx[inl]
    m = refine_motion(x1, x2, estimate_motion(x1, x2, alpha=1.0 / f), alpha=1.0 / f)
    D = np.diag(1.0 / np.asarray(cal.focal_px, float))
    if model == "isotropic":
        C1 = C2 = np.broadcast_to(D @ D, (len(idx), 2, 2))
    else:
        C1, C2 = D @ c.cov1_px[idx] @ D, D @ c.cov2_px[idx] @ D
    X1, X2 = homogeneous(x1), homogeneous(x2)
    E = skew(m.T) @ m.R
    r = sampson_residuals(X1, X2, E)
    g = coordinate_gradients(X1, X2, E)
    s = (np.einsum("ni,nij,nj->n", g[:, :2], C1, g[:, :2])
         + np.einsum("ni,nij,nj->n", g[:, 2:], C2, g[:, 2:]))
    sigma2 = np.sum(r ** 2) / np.sum(s) * len(r) / (len(r) - 5)
    # the sandwich of refine.refined_covariance with per-point s_i (its einsum rejects
    # (N, 2, 2) noise today: "ni,...ij,nj->n"); cov_omega as there (right perturbation)
    J, _ = residual_jacobian(X1, X2, m.R, m.T)
    Hinv = np.linalg.inv(J.T @ J)
    cov_p = Hinv @ ((J * (sigma2 * s)[:, None]).T @ J) @ Hinv
    return m.R, m.R.T @ cov_p[:3, :3] @ m.R


def section_closure(data):
    gt = load_ground_truth(data / "cameras.json")
    names = sorted(gt)
    cal = Calibration(gt[names[0]][0], np.zeros(5), 1536, 1024)
    imgs = {n: load_image(data / "images" / n)[0] for n in names}
    print("\n## triplet closure, consecutive fountain-P11 triplets (z^2 ~ chi^2(3) if honest)")
    print("| noise model | triplets | mean z²/3 | z² ≤ 7.81 (95 %) | median closure ° | median predicted std ° |")
    print("|---|---|---|---|---|---|")
    for model in ("isotropic", "structure tensor"):
        z2, ang, std = [], [], []
        cache = {}
        for a, b, c in zip(names, names[1:], names[2:]):
            for p, q in ((a, b), (b, c), (a, c)):
                if (p, q) not in cache:
                    cache[(p, q)] = pair_motion(imgs[p], imgs[q], cal, model)
            (R01, C01), (R12, C12), (R02, C02) = cache[(a, b)], cache[(b, c)], cache[(a, c)]
            d = rotation_log(R02.T @ R12 @ R01)
            C = C02 + R01.T @ C12 @ R01 + C01
            z2.append(d @ np.linalg.solve(C, d))
            ang.append(np.degrees(np.linalg.norm(d)))
            std.append(np.degrees(np.sqrt(np.trace(C))))
        z2 = np.array(z2)
        print(f"| {model} | {len(z2)} | {np.mean(z2) / 3:.2f} | {np.mean(z2 <= 7.81):.2f} | "
              f"{np.median(ang):.4f} | {np.median(std):.4f} |")


if __name__ == "__main__":
    import sys
    from pathlib import Path
    section_closure(Path(sys.argv[1]) if len(sys.argv) > 1 else
                    Path(__file__).resolve().parents[1].parent / "shared/data/fountain-P11")

"""Spatial correlation and isotropy of the flow's sample errors on synthetic warps of a real
image (issue 14, item 3): is sigma from the residuals (the error across the epipolar line)
representative of the along-line error, and are neighbouring samples' errors independent?

Image 2 = image 1 warped by a known homography (a rotation of the camera plus a tilt), with
Gaussian noise and JPEG compression; the true correspondence of every sample is H x1.
Prints, per warp: the error std along x and y, their correlation, and the correlation of the
errors of samples 1, 2, 3 grid cells apart; then the effective number of independent samples.
"""

import sys
from pathlib import Path

import cv2
import numpy as np

from twoview_cli.calibration import load_image
from twoview_cli.correspondences import find_correspondences

ROOT = Path(__file__).resolve().parents[1]


def homography(rng, f, w, h, angle_deg):
    K = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R, _ = cv2.Rodrigues(axis * np.radians(angle_deg))
    return K @ R @ np.linalg.inv(K)


def warp_pair(grey, H, rng, noise=2.0, quality=90):
    h, w = grey.shape
    g2 = cv2.warpPerspective(grey, H, (w, h), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    g2 = np.clip(g2 + rng.normal(scale=noise, size=g2.shape), 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", g2, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


def lag_correlation(err, grid, lag):
    """Mean correlation of the error components between samples ``lag`` cells apart (x and y
    neighbours), over samples where both are valid."""
    gx, gy = grid
    e = err.reshape(gy, gx, 2)
    out = []
    for a, b in ((e[:, :-lag], e[:, lag:]), (e[:-lag], e[lag:])):
        a, b = a.reshape(-1, 2), b.reshape(-1, 2)
        ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
        for c in range(2):
            out.append(np.corrcoef(a[ok, c], b[ok, c])[0, 1])
    return float(np.mean(out))


def main():
    grey, _ = load_image(ROOT / "samples" / "fountain-P11" / "0004.jpg")
    h, w = grey.shape
    grid = (40, 30)
    rng = np.random.default_rng(0)
    print(f"{'warp':>4} | {'std x px':>8} | {'std y px':>8} | {'corr xy':>7} | "
          f"{'rho 1':>6} | {'rho 2':>6} | {'rho 3':>6} | {'n':>5} | {'n_eff':>6}")
    rows = []
    for k in range(6):
        H = homography(rng, 1.1 * w, w, h, angle_deg=4.0 + k)
        g2 = warp_pair(grey, H, rng)
        corr = find_correspondences(grey, g2, grid=grid)
        x1 = corr.x1_px
        p = np.c_[x1 + 0.0, np.ones(len(x1))] @ H.T
        truth = p[:, :2] / p[:, 2:]
        err = np.where(corr.keep[:, None], corr.x2_px - truth, np.nan)
        ok = np.isfinite(err).all(1)
        # robust: leave out gross errors (> 3 px), which the pipeline's MAGSAC removes
        ok &= np.linalg.norm(np.nan_to_num(err, nan=1e9), axis=1) < 3.0
        err[~ok] = np.nan
        e = err[ok]
        sx, sy = e.std(0)
        cxy = np.corrcoef(e[:, 0], e[:, 1])[0, 1]
        rho = [lag_correlation(err, grid, L) for L in (1, 2, 3)]
        n = int(ok.sum())
        # 2-D lattice: each sample has 4 neighbours at lag 1, 4 at lag 2 along the axes
        n_eff = n / (1 + 4 * max(rho[0], 0) + 4 * max(rho[1], 0) + 4 * max(rho[2], 0))
        rows.append((sx, sy, cxy, *rho, n, n_eff))
        print(f"{k:4d} | {sx:8.3f} | {sy:8.3f} | {cxy:7.3f} | {rho[0]:6.3f} | {rho[1]:6.3f} | "
              f"{rho[2]:6.3f} | {n:5d} | {n_eff:6.0f}")
    r = np.array(rows)
    print(f"mean | {r[:, 0].mean():8.3f} | {r[:, 1].mean():8.3f} | {r[:, 2].mean():7.3f} | "
          f"{r[:, 3].mean():6.3f} | {r[:, 4].mean():6.3f} | {r[:, 5].mean():6.3f} | "
          f"{r[:, 6].mean():5.0f} | {r[:, 7].mean():6.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

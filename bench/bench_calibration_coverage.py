"""Error bars with the calibration's uncertainty, on simulations with perturbed K (issue 14):
how often the actual rotation / translation-direction error falls within 2 estimated std when
the intrinsics used are off by their stated std, with and without the calibration share.

Scene: 150 points of the Section V set-up (synthetic.make_scene), projected with a true K
(f = 800 px, 640 x 480) plus image noise sigma; the estimate uses K drawn from N(K, cov_k) and
the std of cov_k (as a calibration file's intrinsics_std would give them).
"""

import sys

import numpy as np

from twoview_cli.calibration.uncertainty import calibration_inputs
from twoview_cli.calibration import Calibration
from twoview_cli.metrics import rotation_error_deg, translation_error_deg
from twoview_cli.motion import estimate_motion
from twoview_cli.motion.refine import refine_motion
from twoview_cli.motion.refined_covariance import calibration_covariance, refined_covariance
from twoview_cli.synthetic import make_scene

F, C, SIZE = 800.0, (320.0, 240.0), (640, 480)


def trial(rng, sigma_px, std):
    s = make_scene(150, rounding=False, rng=rng)
    px = [x * F + C + rng.normal(scale=sigma_px, size=x.shape) for x in (s.x1_n, s.x2_n)]
    k = np.array([F, F, *C]) + rng.normal(size=4) * std
    cal = Calibration(np.array([[k[0], 0, k[2]], [0, k[1], k[3]], [0, 0, 1.0]]), np.zeros(5), *SIZE)
    x1, x2 = cal.undistort(px[0]), cal.undistort(px[1])
    m = refine_motion(x1, x2, estimate_motion(x1, x2))
    noise = refined_covariance(x1, x2, m, sigma=sigma_px / k[0])
    d1, d2, cov_k = calibration_inputs(cal, cal, std, None, px[0], px[1])
    total = noise.plus(calibration_covariance(x1, x2, m, d1, d2, cov_k))
    er, et = rotation_error_deg(m.R, s.R), translation_error_deg(m.T, s.T)
    return (er <= 2 * noise.rotation_std_deg, et <= 2 * noise.translation_direction_std_deg,
            er <= 2 * total.rotation_std_deg, et <= 2 * total.translation_direction_std_deg,
            noise.rotation_std_deg, total.rotation_std_deg)


def main(trials=400):
    rng = np.random.default_rng(0)
    print(f"{'sigma px':>8} | {'K std px':>8} | {'noise only: R':>13} | {'T':>5} | "
          f"{'with calib: R':>13} | {'T':>5} | {'R std noise':>11} | {'R std total':>11}")
    for sigma_px, kstd in ((0.5, 0.0), (0.5, 2.0), (0.5, 5.0), (0.2, 5.0)):
        std = np.full(4, kstd)
        r = np.array([trial(rng, sigma_px, std) for _ in range(trials)], float)
        print(f"{sigma_px:8.1f} | {kstd:8.1f} | {r[:, 0].mean():13.1%} | {r[:, 1].mean():5.1%} | "
              f"{r[:, 2].mean():13.1%} | {r[:, 3].mean():5.1%} | {np.median(r[:, 4]):11.4f} | "
              f"{np.median(r[:, 5]):11.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

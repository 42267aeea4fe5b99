"""Time the Weng et al. algorithm (steps 1-5 + image error), its covariance (Section III), the
refined covariance and the calibration's share (issue 14's "whole covariance").

Usage: OMP_NUM_THREADS=1 python bench/bench_motion.py
Prints a table: n, algorithm ms, Section III covariance ms, refined + calibration covariance
ms (pinhole K: analytic dx/dk), peak traced memory (MB).
"""

import os
import tracemalloc

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from twoview_cli.calibration.uncertainty import calibration_inputs  # noqa: E402
from twoview_cli.calibration import Calibration  # noqa: E402
from twoview_cli.motion import estimate_motion, linear_solution  # noqa: E402
from twoview_cli.motion.covariance import motion_covariance  # noqa: E402
from twoview_cli.motion.refine import refine_motion  # noqa: E402
from twoview_cli.motion.refined_covariance import (calibration_covariance, linearize,  # noqa: E402
                                                   refined_covariance)
from twoview_cli.synthetic import make_scene  # noqa: E402

from timing import best_s  # noqa: E402


def best_ms(fn, repeat):
    return 1e3 * best_s(fn, repeat)


def main():
    print(f"{'n':>7} | {'algorithm ms':>12} | {'covariance ms':>13} | {'refined+calib ms':>16} | "
          f"{'alg MB':>7} | {'cov MB':>7}")
    f, c = 800.0, 400.0
    cal = Calibration(np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]]), np.zeros(5), 801, 801)
    std = np.array([2.0, 2.0, 1.0, 1.0])
    for n in (169, 1_000, 10_000, 100_000):
        s = make_scene(n, rng=np.random.default_rng(n), max_tries=100_000)
        r = linear_solution(s.x1_obs, s.x2_obs)
        ref = refine_motion(s.x1_obs, s.x2_obs, estimate_motion(s.x1_obs, s.x2_obs))
        px1, px2 = s.x1_obs * f + c, s.x2_obs * f + c
        rep = 20 if n < 100_000 else 5
        t_alg = best_ms(lambda: estimate_motion(s.x1_obs, s.x2_obs), rep)
        t_cov = best_ms(lambda: motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma), rep)

        def whole():      # as estimation.estimate_general: one linearization for both shares
            lin = linearize(s.x1_obs, s.x2_obs, ref)
            noise = refined_covariance(s.x1_obs, s.x2_obs, ref, sigma=s.sigma, linearization=lin)
            d1, d2, cov_k = calibration_inputs(cal, cal, std, None, px1, px2, s.x1_obs, s.x2_obs)
            return noise.plus(calibration_covariance(s.x1_obs, s.x2_obs, ref, d1, d2, cov_k,
                                                     linearization=lin))
        t_whole = best_ms(whole, rep)
        peaks = []
        for fn in (lambda: estimate_motion(s.x1_obs, s.x2_obs),
                   lambda: motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma)):
            tracemalloc.start()
            fn()
            peaks.append(tracemalloc.get_traced_memory()[1] / 1e6)
            tracemalloc.stop()
        print(f"{n:>7} | {t_alg:>12.2f} | {t_cov:>13.2f} | {t_whole:>16.2f} | {peaks[0]:>7.1f} | "
              f"{peaks[1]:>7.1f}")


if __name__ == "__main__":
    main()

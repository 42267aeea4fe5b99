"""Time the Weng et al. algorithm (steps 1-5 + image error) and its covariance (Section III).

Usage: OMP_NUM_THREADS=1 python bench/bench_motion.py
Prints a table: n, algorithm ms, covariance ms, peak traced memory of the covariance (MB).
"""

import os
import time
import tracemalloc

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from twoview_cli.motion import estimate_motion  # noqa: E402
from twoview_cli.motion.covariance import motion_covariance  # noqa: E402
from twoview_cli.synthetic import make_scene  # noqa: E402


def best_ms(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * min(times)


def main():
    print(f"{'n':>7} | {'algorithm ms':>12} | {'covariance ms':>13} | {'alg MB':>7} | {'cov MB':>7}")
    for n in (169, 1_000, 10_000, 100_000):
        s = make_scene(n, rng=np.random.default_rng(n), max_tries=100_000)
        r = estimate_motion(s.x1_obs, s.x2_obs)
        rep = 20 if n < 100_000 else 5
        t_alg = best_ms(lambda: estimate_motion(s.x1_obs, s.x2_obs), rep)
        t_cov = best_ms(lambda: motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma), rep)
        peaks = []
        for fn in (lambda: estimate_motion(s.x1_obs, s.x2_obs),
                   lambda: motion_covariance(s.x1_obs, s.x2_obs, r, sigma=s.sigma)):
            tracemalloc.start()
            fn()
            peaks.append(tracemalloc.get_traced_memory()[1] / 1e6)
            tracemalloc.stop()
        print(f"{n:>7} | {t_alg:>12.2f} | {t_cov:>13.2f} | {peaks[0]:>7.1f} | {peaks[1]:>7.1f}")


if __name__ == "__main__":
    main()

"""OpenCV's EdgeAwareInterpolator on matches that share an image-1 pixel: raw, and through
correspondences.interpolated.one_per_pixel (what the `interpolated` guidance gives it).

Each run is a fresh process (a crash must not end the count): 10-40 random matches on a
blurred-noise 640 x 427 image, each repeated three times with +-0.3 px jitter (as SIFT's
several orientations of one point), K = all of them.  Counts: segfaults (or any other non-zero
exit) and maps with a non-finite value.  The failure reads memory outside the match array, so
it comes and goes between runs of one seed.

    python bench/bench_interpolator.py [--runs 60]
"""

import argparse
import subprocess
import sys

CHILD = r"""
import sys, numpy as np, cv2
from twoview_cli.correspondences.interpolated import one_per_pixel
seed, fix = int(sys.argv[1]), sys.argv[2] == "fix"
rng = np.random.default_rng(seed)
grey = cv2.GaussianBlur((rng.random((427, 640)) * 255).astype(np.uint8), (0, 0), 2)
n = int(rng.integers(10, 40))
p1 = rng.uniform(0, [639, 426], size=(n, 2))
p2 = p1 + rng.normal(0, 3, p1.shape) + 5
p1, p2 = np.repeat(p1, 3, 0) + rng.uniform(-0.3, 0.3, (3 * n, 2)), np.repeat(p2, 3, 0)
if fix:
    keep = one_per_pixel(p1, grey.shape)
    p1, p2 = p1[keep], p2[keep]
c = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
eai = cv2.ximgproc.createEdgeAwareInterpolator()
eai.setK(int(min(128, len(p1))))
f = eai.interpolate(c, np.float32(p1).reshape(-1, 1, 2), c, np.float32(p2).reshape(-1, 1, 2))
sys.exit(3 if not np.isfinite(f).all() else 0)
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=60)
    a = ap.parse_args()
    print("| matches given | runs | crashed | non-finite map |\n|---|---|---|---|")
    for mode in ("raw", "fix"):
        rc = [subprocess.run([sys.executable, "-c", CHILD, str(s), mode],
                             capture_output=True).returncode for s in range(a.runs)]
        crashed = sum(r not in (0, 3) for r in rc)
        print(f"| {'one per pixel' if mode == 'fix' else 'as they are'} | {a.runs} | {crashed} "
              f"| {sum(r == 3 for r in rc)} |")


if __name__ == "__main__":
    main()

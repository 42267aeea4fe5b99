"""The mirror test's two ingredients, measured (correspondences/mirror.py, issue 18).

1. Agreement of the permuted descriptors with SIFT computed on the flipped image, at the
   mirrored keypoints (x' = w - 0.5 - x, angle 180 - angle, same size and octave), on every
   image of fountain-P11, the chessboard set, two grail views and one Sony view, each reduced
   to 640 px as the guidance does: per image the doubled octave's worst relative difference,
   the median and 90th percentile over all features, the unpermuted descriptors' median, and
   the share whose permuted descriptor's nearest neighbour is its own mirror (the tolerances
   of tests/test_mirror.py).
2. Cost, min over --reps runs on three pairs: the guidance's SIFT (sift_matches: SIFT on
   both copies and the ratio test), the mirror test as built ((b): one ratio-test match of
   the permuted descriptors and one homography), and the alternative (a): SIFT on the
   flipped copy of image 2, then the same match and homography; and the ratio test alone,
   OpenCV's BFMatcher against guidance.ratio_pairs (the same matches).

Usage: nice python bench/bench_mirror.py [--reps N]
"""

import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"

from twoview_cli.correspondences.guidance import _reduce, ratio_pairs, sift_features, sift_matches
from twoview_cli.correspondences.interpolated import fundamental_inliers
from twoview_cli.correspondences.mirror import (homography_inliers, mirror_evidence,
                                                mirrored_descriptors)
from twoview_cli.flow_resolution import read_pair

sys.path.insert(0, str(ROOT / "tests"))
from mirror_check import descriptors_on_flip  # noqa: E402
from timing import best_s  # noqa: E402


def agreement(path):
    """-> (n, doubled-octave max, median, p90, unpermuted median, nearest-is-mirror share)."""
    r = _reduce(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE), 640)[0]
    k, d, dm = descriptors_on_flip(r)
    norm = np.linalg.norm(d, axis=1)
    err = np.linalg.norm(mirrored_descriptors(d) - dm, axis=1) / norm
    raw = np.linalg.norm(d - dm, axis=1) / norm
    octave = np.array([(p.octave & 255) - 256 * ((p.octave & 255) > 127) for p in k])
    i, j = ratio_pairs(mirrored_descriptors(d), dm, 1.0)
    nn = np.full(len(d), -1)
    nn[i] = j
    return (len(k), err[octave == -1].max(), np.median(err), np.percentile(err, 90),
            np.median(raw), np.mean(nn == np.arange(len(d))))


def best(f, reps):
    """Best of reps, milliseconds."""
    return 1e3 * best_s(f, reps)


def bf_ratio(d1, d2, ratio=0.8):
    bf = cv2.BFMatcher(cv2.NORM_L2)
    return [m[0] for m in bf.knnMatch(d1, d2, k=2) if m[0].distance < ratio * m[1].distance]


def cost(p1, p2, reps):
    pair = read_pair(p1, p2, 1536, 10**9)
    m = sift_matches(pair.grey1, pair.grey2, 640)
    direct = int(fundamental_inliers(m.p1, m.p2, 1.0).sum())

    def flipped_sift():
        f = sift_features(np.ascontiguousarray(m.r2[:, ::-1]), 2000)
        i, j = ratio_pairs(m.f1.desc, f.desc, 0.8)
        return homography_inliers(m.f1.pts[i], f.pts[j])
    return dict(guidance_sift=best(lambda: sift_matches(pair.grey1, pair.grey2, 640), reps),
                b_permuted=best(lambda: mirror_evidence(m, direct), reps),
                a_flipped_sift=best(flipped_sift, reps),
                bfmatcher=best(lambda: bf_ratio(m.f1.desc, m.f2.desc), reps),
                ratio_pairs=best(lambda: ratio_pairs(m.f1.desc, m.f2.desc, 0.8), reps))


def main():
    reps = int(sys.argv[sys.argv.index("--reps") + 1]) if "--reps" in sys.argv else 5
    cv2.setNumThreads(1)
    images = (sorted((DATA / "fountain-P11" / "images").glob("*.jpg"))
              + sorted((DATA / "chessboard").glob("*.jpg"))
              + [DATA / "panorama-grail" / "images" / f"grail0{i}.jpg" for i in (0, 5)]
              + [DATA / "panorama-sony-a6300" / "images" / "DSC07328.JPG"])
    print("| image | features | doubled octave max | median | p90 | unpermuted median | nearest is mirror |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for p in images:
        a = agreement(p)
        rows.append(a)
        print(f"| {p.name} | {a[0]} | {a[1]:.2e} | {a[2]:.3f} | {a[3]:.3f} | {a[4]:.3f} | {a[5]:.3f} |")
    r = np.array(rows)
    print(f"| all {len(r)} | | max {r[:, 1].max():.2e} | max {r[:, 2].max():.3f} | max {r[:, 3].max():.3f} "
          f"| min {r[:, 4].min():.3f} | min {r[:, 5].min():.3f} |\n")
    sony = DATA / "panorama-sony-a6300" / "images"
    pairs = [(DATA / "fountain-P11" / "images" / "0004.jpg", DATA / "fountain-P11" / "images" / "0005.jpg"),
             (sony / "DSC07328.JPG", sony / "DSC07329.JPG"),
             (DATA / "chessboard" / "left01.jpg", DATA / "chessboard" / "left02.jpg")]
    print(f"ms, min of {reps}: | pair | guidance SIFT | (b) permuted | (a) flipped SIFT | BFMatcher | ratio_pairs |")
    print("|---|---|---|---|---|---|")
    for p1, p2 in pairs:
        c = cost(p1, p2, reps)
        print(f"| {p1.stem}-{p2.stem} | {c['guidance_sift']:.0f} | {c['b_permuted']:.0f} | "
              f"{c['a_flipped_sift']:.0f} | {c['bfmatcher']:.0f} | {c['ratio_pairs']:.0f} |")


if __name__ == "__main__":
    main()

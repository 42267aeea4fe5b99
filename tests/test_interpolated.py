"""The edge-aware interpolation of the `interpolated` guidance: the matches it is given.

OpenCV's EdgeAwareInterpolator seeds one geodesic region per image-1 pixel; of several matches
that round to one pixel only one gets a region, so fewer matches are reachable than its K
nearest neighbours, and it reads the missing ones from before its match array: NaN in the map,
or a segfault (seen in batch workers; reproduced with duplicated matches, ~1 run in 15).
interpolated.one_per_pixel gives it one match per pixel."""

import numpy as np

from twoview_cli.correspondences.interpolated import interpolated_map, one_per_pixel


def test_one_match_per_pixel_as_opencv_rounds_them():
    p = np.array([[10.2, 5.1], [10.45, 4.6],        # both round to (10, 5): one kept
                  [10.6, 5.0],                      # (11, 5)
                  [639.2, 3.0], [639.7, 3.0],       # (639, 3): the second is clamped onto it
                  [-0.6, 3.0], [640.0, 3.0], [np.nan, 1.0], [5.0, 426.9]])   # outside, NaN
    keep = one_per_pixel(p, (427, 640))
    assert keep.tolist() == [0, 2, 3, 8]


def test_duplicated_matches_give_a_finite_map():
    """Matches repeated three times with sub-pixel jitter (as SIFT's several orientations of one
    point), K = all of them: every map finite, on every seed."""
    import cv2
    for seed in range(12):
        rng = np.random.default_rng(seed)
        grey = cv2.GaussianBlur((rng.random((427, 640)) * 255).astype(np.uint8), (0, 0), 2)
        p1 = rng.uniform(0, [639, 426], size=(int(rng.integers(10, 40)), 2))
        p2 = p1 + rng.normal(0, 3, p1.shape) + 5
        p1, p2 = np.repeat(p1, 3, 0) + rng.uniform(-0.3, 0.3, (3 * len(p1), 2)), np.repeat(p2, 3, 0)
        m = interpolated_map(grey, grey, p1, p2, grey.shape, np.eye(3), np.eye(3))
        assert m.shape == (427, 640, 2) and np.isfinite(m).all(), seed
        # where the matches are, the map sends them near their targets
        keep = one_per_pixel(p1, grey.shape)
        xy = np.round(p1[keep]).astype(int).clip(0, [639, 426])
        assert np.median(np.abs(m[xy[:, 1], xy[:, 0]] - p2[keep])) < 5

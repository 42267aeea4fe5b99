"""Keypoints and tracks of a folder from its pairs' correspondences (pure numpy).

Every pair (i, j) samples image i at the same positions (the sample grid of image i, or the
points it was given: correspondences/linked.py), so a sample of image i seen by the pairs
(i, i+1) and (i, i+2) is one keypoint matched into both: a track of length 3 or more.  A
position in an image is one keypoint wherever it comes from: positions are merged when they
agree within ``merge_px`` (a landing of pair (i, j) on a sample of image j, or on another
pair's landing), so tracks also pass through image j.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .matches import PairMatches

#: Positions of one image closer than this (pixels) are one keypoint.
MERGE_PX = 0.5


@dataclass(frozen=True)
class Keypoints:
    """keypoints[name] (K, 2): every keypoint of an image, pixels (OpenCV origin);
    matches[(name1, name2)] (M, 2) int: keypoint indices in image 1 and image 2 of each used
    correspondence of the pair (pairs in the order given); colours[name] (K, 3) uint8."""

    keypoints: dict[str, np.ndarray]
    colours: dict[str, np.ndarray]
    matches: dict[tuple[str, str], np.ndarray]


class _Image:
    """The keypoints of one image, positions snapped to a grid of merge_px cells."""

    def __init__(self, merge_px: float):
        self.merge_px, self.cells, self.xy, self.rgb = merge_px, {}, [], []

    def add(self, x_px: np.ndarray, colours: np.ndarray) -> np.ndarray:
        """Index of each position (N, 2), a new keypoint unless one lies within merge_px."""
        out = np.empty(len(x_px), int)
        cell = np.floor(x_px / self.merge_px).astype(np.int64)
        for k, (p, c) in enumerate(zip(x_px, cell)):
            hit = -1
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for idx in self.cells.get((c[0] + dx, c[1] + dy), ()):
                        if np.hypot(*(self.xy[idx] - p)) <= self.merge_px:
                            hit = idx
                            break
            if hit < 0:
                hit = len(self.xy)
                self.xy.append(p)
                self.rgb.append(colours[k])
                self.cells.setdefault((c[0], c[1]), []).append(hit)
            out[k] = hit
        return out


def _first(v: np.ndarray) -> np.ndarray:
    """(N,) bool: the first occurrence of each value of v (N,)."""
    keep = np.zeros(len(v), bool)
    keep[np.unique(v, return_index=True)[1]] = True
    return keep


def build_keypoints(pairs: Sequence[PairMatches], merge_px: float = MERGE_PX) -> Keypoints:
    """Keypoints of every image and each pair's matches between them.  -> Keypoints.

    A pair whose two correspondences fall on one keypoint of an image keeps the first.
    """
    images: dict[str, _Image] = {}
    matches = {}
    for p in pairs:
        a = images.setdefault(p.image1, _Image(merge_px)).add(p.x1_px, p.colours)
        b = images.setdefault(p.image2, _Image(merge_px)).add(p.x2_px, p.colours)
        m = np.column_stack([a, b])
        keep = _first(m[:, 0]) & _first(m[:, 1])
        matches[(p.image1, p.image2)] = m[keep]
    return Keypoints(keypoints={n: np.asarray(im.xy, float).reshape(-1, 2) for n, im in images.items()},
                     colours={n: np.asarray(im.rgb, np.uint8).reshape(-1, 3) for n, im in images.items()},
                     matches=matches)


def track_lengths(kp: Keypoints) -> np.ndarray:
    """Length (number of images) of every track of the match graph: connected components of
    the keypoints (union-find), those of at least 2 images.  -> (T,) int."""
    names = sorted(kp.keypoints)
    sizes = [len(kp.keypoints[n]) for n in names]
    offset = dict(zip(names, np.cumsum([0] + sizes[:-1]).tolist()))
    parent = np.arange(int(sum(sizes)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (a, b), m in kp.matches.items():
        for i, j in zip(m[:, 0] + offset[a], m[:, 1] + offset[b]):
            parent[find(i)] = find(j)
    if not len(parent):
        return np.zeros(0, int)
    roots = np.array([find(i) for i in range(len(parent))])
    image = np.repeat(np.arange(len(names)), sizes)
    track_image = np.unique(np.column_stack([roots, image]), axis=0)   # one row per (track, image)
    lengths = np.unique(track_image[:, 0], return_counts=True)[1]
    return lengths[lengths >= 2]

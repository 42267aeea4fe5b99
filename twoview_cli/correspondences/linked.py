"""Samples at given points of image 1 (track linking for ``batch --reconstruct``): the points
another pair landed on in this image, so that a track passes from pair to pair, plus the
grid's own sample in every cell that holds none of them."""

import numpy as np

from ..errors import ShapeError


def with_given_points(samples: np.ndarray, given: np.ndarray, size: tuple[int, int],
                      grid: tuple[int, int]) -> np.ndarray:
    """The given points inside the image, then the samples of the grid cells without one.

    samples (G, 2): one per cell of grid (columns, rows), in any order; given (M, 2): points
    in the same pixels (of an image of size (width, height)).  -> (K, 2) float64, the given
    points first (in their order), then the kept samples (in theirs).
    """
    given = np.asarray(given, float)
    if given.ndim != 2 or given.shape[1] != 2:
        raise ShapeError("points1_px", "(M, 2)", given.shape)
    w, h = size
    inside = (np.isfinite(given).all(1) & (given[:, 0] >= 0) & (given[:, 0] <= w - 1)
              & (given[:, 1] >= 0) & (given[:, 1] <= h - 1))
    given = given[inside]
    cw, ch = w / grid[0], h / grid[1]

    def cell(p):
        c = np.clip(np.floor(p[:, 0] / cw), 0, grid[0] - 1)
        r = np.clip(np.floor(p[:, 1] / ch), 0, grid[1] - 1)
        return (r * grid[0] + c).astype(np.int64)

    empty = ~np.isin(cell(samples), cell(given))
    return np.vstack([given, samples[empty]])

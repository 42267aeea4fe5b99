"""Samples at given points of image 1 (track linking for ``batch --reconstruct``): the points
another pair landed on in this image, so that a track passes from pair to pair.  One sample
per grid cell as before (row by row, so that noise.correlation_inflation still finds each
sample's neighbours): in a cell that holds given points, the one nearest the cell's own
sample replaces it."""

import numpy as np

from ..errors import ShapeError


def with_given_points(samples: np.ndarray, given: np.ndarray, size: tuple[int, int],
                      grid: tuple[int, int]) -> np.ndarray:
    """The grid's samples with given points in their place where a cell holds one.

    samples (gx*gy, 2): one per cell of grid (columns gx, rows gy), row by row; given (M, 2):
    points in the same pixels, of an image of size (width, height) (those outside are
    ignored).  -> (gx*gy, 2) float64, same order; a cell's sample is replaced by the given
    point of that cell nearest to it.
    """
    given = np.asarray(given, float)
    if given.ndim != 2 or given.shape[1] != 2:
        raise ShapeError("points1_px", "(M, 2)", given.shape)
    gx, gy = grid
    if len(samples) != gx * gy:
        raise ShapeError("samples", f"({gx * gy}, 2)", np.shape(samples))
    w, h = size
    inside = (np.isfinite(given).all(1) & (given[:, 0] >= 0) & (given[:, 0] <= w - 1)
              & (given[:, 1] >= 0) & (given[:, 1] <= h - 1))
    given = given[inside]
    out = np.array(samples, float)
    if not len(given):
        return out
    col = np.clip(np.floor(given[:, 0] * gx / w), 0, gx - 1).astype(np.int64)
    row = np.clip(np.floor(given[:, 1] * gy / h), 0, gy - 1).astype(np.int64)
    cell = row * gx + col
    dist = np.linalg.norm(given - out[cell], axis=1)
    order = np.lexsort((dist, cell))                  # by cell, nearest first
    first = np.ones(len(order), bool)
    first[1:] = cell[order][1:] != cell[order][:-1]
    pick = order[first]
    out[cell[pick]] = given[pick]
    return out

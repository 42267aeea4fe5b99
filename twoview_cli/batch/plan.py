"""Planning a batch: the image sequences, their pairs, their calibration and output folders."""

import hashlib
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..calibration import Calibration

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".ppm", ".pgm", ".webp"}
FOLDER_CALIB = "calib.yaml"
#: A --pairs step=K with more digits than this is larger than any sequence.
_MAX_STEP_DIGITS = 18


@dataclass(frozen=True)
class PairJob:
    """One pair to process: two images of one folder, the folder's calibration (used for both
    images), the pair's output folder ``OUT/<folder>/<stem1>__<stem2>``; points1_px (M, 2) or
    None: pixels of image 1 to sample where they fall (``--reconstruct``'s track linking)."""

    folder: str
    image1: Path
    image2: Path
    calib: "Calibration"
    out_dir: Path
    points1_px: "np.ndarray | None" = field(default=None, compare=False, repr=False)


def natural_key(name: str) -> list:
    """Sort key with digit runs compared as numbers: ``img2`` before ``img10``."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def list_images(folder: str | Path) -> list[Path]:
    """Image files of ``folder`` (by suffix, hidden files ignored), naturally sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder of images")
    files = [p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")
             and p.suffix.lower() in IMAGE_SUFFIXES]
    return sorted(files, key=lambda p: natural_key(p.name))


def parse_pairs(spec: str) -> tuple[str, int]:
    """``consecutive`` | ``all`` | ``step=K`` | ``window=K`` -> ("step", 1) | ("all", 0) |
    ("step", K) | ("window", K).

    Raises InputError for anything else, K < 1, or a K too long to be a number of images."""
    spec = str(spec).strip().lower()
    if spec == "consecutive":
        return "step", 1
    if spec == "all":
        return "all", 0
    m = re.fullmatch(r"(step|window)\s*=\s*(\d+)", spec)
    if m:
        digits = m.group(2).lstrip("0")
        if len(digits) > _MAX_STEP_DIGITS:
            raise InputError(f"--pairs {m.group(1)}=K: K has {len(digits)} digits, more images than "
                             "any sequence holds; give K smaller than the number of images")
        if digits:
            return m.group(1), int(digits)
    raise InputError("--pairs must be consecutive, all, step=K or window=K with K >= 1, "
                     f"got {spec!r}")


def pair_indices(n: int, spec: str) -> list[tuple[int, int]]:
    """Index pairs (i, j), i < j, of n naturally sorted images for a --pairs spec.

    consecutive: (i, i+1); step=K: (i, i+K); window=K: every i < j <= i+K (n K - K (K+1) / 2
    pairs, COLMAP's sequential matching); all: every i < j.
    """
    kind, k = parse_pairs(spec)
    if kind == "all":
        k = n
    if kind in ("all", "window"):
        return [(i, j) for i in range(n) for j in range(i + 1, min(i + k, n - 1) + 1)]
    return [(i, i + k) for i in range(n - k)]


def with_closure_pairs(indices: list[tuple[int, int]], n: int) -> list[tuple[int, int]]:
    """The pair indices with every (i, i+1) and (i, i+2) of n images added, sorted."""
    return sorted(set(indices) | {(i, i + 1) for i in range(n - 1)} | {(i, i + 2) for i in range(n - 2)})


def calibration_sha256(calib: "Calibration") -> str:
    """SHA-256 (hex) of what a pair's motion depends on in a calibration: K (3, 3), the
    distortion coefficients and the image size.  Recorded in each completion marker, so
    ``--resume`` redoes the pairs whose calibration changed (exact float values: any edit of
    the file's numbers counts)."""
    canonical = {"model": calib.model, "K": np.asarray(calib.K, float).tolist(),
                 "dist": np.asarray(calib.dist, float).ravel().tolist(),
                 "width": int(calib.width), "height": int(calib.height)}
    return hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()


def plan_batch(dirs: Sequence[str | Path], calib_path: str | Path | None, out: str | Path,
               pairs: str = "consecutive", closure: bool = False) -> list[PairJob]:
    """Every pair of every folder, in folder order, then pair order.

    dirs: folders of images; a ``calib.yaml`` inside a folder overrides ``calib_path`` (which
    may be None when every folder has one).  Outputs go to ``out/<folder name>/<a>__<b>/``.
    Raises InputError (usage) for a missing folder, a folder with fewer than two images or no
    calibration, two folders with the same name, two images with the same stem, or a --pairs
    spec that gives no pair.  closure: add every (i, i+1) and (i, i+2) (the closure triplets).
    """
    from ..calibration import read_calibration
    if not dirs:
        raise InputError("give at least one folder of images")
    kind, k = parse_pairs(pairs)
    out, jobs, seen, most = Path(out), [], {}, 0
    default = read_calibration(calib_path) if calib_path else None
    for d in map(Path, dirs):
        images = list_images(d)
        label = d.resolve().name
        if label in seen:
            raise InputError(f"folders {seen[label]} and {d} have the same name {label!r}; "
                             "their outputs would collide")
        seen[label] = d
        if len(images) < 2:
            raise InputError(f"{d} holds {len(images)} image(s); a sequence needs at least two")
        stems = [p.stem for p in images]
        if len(set(stems)) < len(stems):
            raise InputError(f"{d} holds several images with the same name stem; rename them")
        local = d / FOLDER_CALIB
        cal = read_calibration(local) if local.is_file() else default
        if cal is None:
            raise InputError(f"{d} has no {FOLDER_CALIB} and no --calib was given")
        most = max(most, len(images))
        indices = pair_indices(len(images), pairs)
        if closure:
            indices = with_closure_pairs(indices, len(images))
        for i, j in indices:
            jobs.append(PairJob(folder=label, image1=images[i], image2=images[j], calib=cal,
                                out_dir=out / label / f"{images[i].stem}__{images[j].stem}"))
    if not jobs:
        raise InputError(f"--pairs {pairs} gives no pair: step={k} needs more than {k} images "
                         f"in a folder, the largest holds {most}")
    return jobs

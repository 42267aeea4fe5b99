"""Ground truth: a ``cameras.json`` as in fountain-P11, and the relative motion of a pair."""

import json
from pathlib import Path

import numpy as np

from .errors import InputError


def load_ground_truth(path):
    """cameras.json -> {image name: (K (3, 3), R (3, 3), t (3,))}, world-to-camera
    ``x_cam = R x_world + t``."""
    try:
        data = json.loads(Path(path).read_text())
        return {c["image"]: (np.array(c["K"], float), np.array(c["R"], float), np.array(c["t"], float))
                for c in data["cameras"]}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path}: not a readable cameras.json ({e})") from e


def relative_motion(gt, name1, name2):
    """Ground-truth ``x2 = R x1 + T`` between two images: R = R2 R1^T, T = t2 - R t1."""
    try:
        (_, R1, t1), (_, R2, t2) = gt[name1], gt[name2]
    except KeyError as e:
        raise InputError(f"no ground truth for image {e}") from e
    R = R2 @ R1.T
    return R, t2 - R @ t1

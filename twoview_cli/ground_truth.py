"""Ground truth: a ``cameras.json`` as in fountain-P11, the relative motion of a pair, and the
actual errors of an estimated motion against it."""

import json
from pathlib import Path

import numpy as np

from .errors import InputError

#: {image name: (K (3, 3), R (3, 3), t (3,))}, world-to-camera ``x_cam = R x_world + t``.
GroundTruth = dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
#: Largest |R R^T - I| of a ground-truth rotation: fountain-P11's, written to 7 digits, reach
#: 1e-6.
ROTATION_TOL = 1e-4


def _camera(c: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, R, t) of one cameras.json entry; ValueError unless K and R are 3 x 3, t has 3
    entries, all finite, and R is a rotation (ROTATION_TOL, determinant +1)."""
    K, R, t = (np.array(c[k], float) for k in ("K", "R", "t"))
    if K.shape != (3, 3) or R.shape != (3, 3) or t.shape != (3,):
        raise ValueError(f"{c['image']}: K and R must be 3 x 3 and t of 3 numbers, got shapes "
                         f"{K.shape}, {R.shape}, {t.shape}")
    if not all(np.isfinite(a).all() for a in (K, R, t)):
        raise ValueError(f"{c['image']}: K, R or t is not finite")
    off = float(np.abs(R @ R.T - np.eye(3)).max())
    if off > ROTATION_TOL or np.linalg.det(R) <= 0:
        raise ValueError(f"{c['image']}: R is not a rotation (|R R^T - I| = {off:.2g}, "
                         f"det {np.linalg.det(R):.3g})")
    return K, R, t


def load_ground_truth(path: str | Path, registered_only: bool = False) -> GroundTruth:
    """cameras.json -> {image name: (K (3, 3), R (3, 3), t (3,))}, world-to-camera
    ``x_cam = R x_world + t``.  registered_only: skip the entries with ``"registered": false``
    (a reconstruction's cameras.json lists every image of its folder).  Raises InputError for
    an unreadable or malformed file."""
    try:
        data = json.loads(Path(path).read_text())
        return {c["image"]: _camera(c) for c in data["cameras"]
                if not (registered_only and c.get("registered") is False)}
    except KeyError as e:
        raise InputError(f"{path}: not a readable cameras.json (no {e} entry)") from e
    except (OSError, ValueError, TypeError) as e:
        raise InputError(f"{path}: not a readable cameras.json ({e})") from e


def relative_motion(gt: GroundTruth, name1: str, name2: str) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth ``x2 = R x1 + T`` between two images: R = R2 R1^T (3, 3), T = t2 - R t1 (3,)."""
    try:
        (_, R1, t1), (_, R2, t2) = gt[name1], gt[name2]
    except KeyError as e:
        raise InputError(f"no ground truth for image {e}") from e
    R = R2 @ R1.T
    return R, t2 - R @ t1


def pair_errors(gt: GroundTruth, name1: str, name2: str, R: np.ndarray,
                T: np.ndarray | None) -> tuple[float, float | None]:
    """Actual errors (degrees) of an estimated ``x2 = R x1 + T`` (R (3, 3), T (3,) direction or
    None when T ~ 0) against the ground truth of images name1 -> name2: (rotation error,
    translation-direction error or None), by metrics.rotation_error_deg and
    metrics.translation_error_deg."""
    from .metrics import rotation_error_deg, translation_error_deg
    R_gt, T_gt = relative_motion(gt, name1, name2)
    return (rotation_error_deg(R, R_gt),
            None if T is None else translation_error_deg(np.asarray(T, float), T_gt))

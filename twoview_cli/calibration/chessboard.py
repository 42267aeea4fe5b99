"""Chessboard calibration: detection, sub-pixel refinement, then :func:`calibrate_views` (the
one solver of every board: ``cv2.calibrateCameraExtended`` for the pinhole model,
``cv2.fisheye.calibrate`` for the fisheye one), shared with charuco.py."""

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import fisheye
from .model import MODELS, Calibration
from ..errors import InputError, OutputError
from ..fileio import atomic_path
from .images import DEFAULT_MAX_PIXELS, load_image

BOARD_SIDES = (3, 1000)       # findChessboardCorners needs more than 2 inner corners per side


PINHOLE_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
FISHEYE_NAMES = ("fx", "fy", "cx", "cy") + fisheye.NAMES


@dataclass(frozen=True)
class BoardCalibration:
    """Result of :func:`calibrate_chessboard` and :func:`charuco.calibrate_charuco`."""

    calibration: Calibration
    rms_px: float
    per_view_errors: dict          # image path -> RMS reprojection error (px)
    skipped: list                  # image paths where the board was not found
    std_intrinsics: dict           # fx, fy, cx, cy, k1.. -> standard deviation


ChessboardCalibration = BoardCalibration


def check_model(model: str) -> str:
    """model, checked: one of MODELS.  Raises InputError."""
    if model not in MODELS:
        raise InputError(f"the camera model must be one of {', '.join(MODELS)}, got {model!r:.40}")
    return model


def calibrate_views(objpts: list, imgpts: list, used: list, size: tuple, model: str,
                    extra: dict, what: str) -> BoardCalibration:
    """Intrinsics from board views: objpts per view (N_i, 3) board points, imgpts (N_i, 2)
    pixels, used the views' image paths, size (w, h); model "pinhole"
    (``cv2.calibrateCameraExtended``, 5 Brown coefficients) or "fisheye"
    (``cv2.fisheye.calibrate``, k1..k4; std from the Gauss-Newton covariance, see
    fisheye.intrinsics_std).  ``extra`` goes into the file; ``what`` names the board in messages.
    Raises InputError when OpenCV's calibration fails or gives an invalid camera."""
    import cv2
    from ..errors import CalibrationError
    try:
        if model == "fisheye":
            rms, K, dist, std, per_view = fisheye.calibrate(objpts, imgpts, size)
            names = FISHEYE_NAMES
        else:
            obj = [np.asarray(o, np.float32).reshape(-1, 3) for o in objpts]
            img = [np.asarray(i, np.float32).reshape(-1, 1, 2) for i in imgpts]
            rms, K, dist, _, _, std_in, _, per_view = cv2.calibrateCameraExtended(
                obj, img, size, None, None)
            dist = dist.ravel()
            std = std_in.ravel()[:4 + dist.size]
            names = PINHOLE_NAMES
    except (cv2.error, np.linalg.LinAlgError) as e:
        raise InputError(f"OpenCV's {model} calibration failed on the {len(used)} {what} views: "
                         f"{' '.join(str(e).split())[:200]}") from e
    per_view = {p: float(e) for p, e in zip(used, np.ravel(per_view))}
    extra = {"avg_reprojection_error": float(rms),
             "per_view_reprojection_errors": [per_view[p] for p in used], **extra,
             "nr_of_frames": len(used)}
    try:
        calib = Calibration(K=K, dist=dist, width=int(size[0]), height=int(size[1]), extra=extra,
                            source=f"the {what} calibration", std=std, model=model)
    except CalibrationError as e:
        raise CalibrationError(f"{e}; use more views, covering the image to its corners") from e
    return BoardCalibration(calib, float(rms), per_view, [],
                            {k: float(v) for k, v in zip(names, std)})


def board_views(paths: Sequence[str | Path], max_pixels: int):
    """Yield (path, grey (H, W) uint8, colour (H, W, 3) RGB, size (W, H)) of each calibration
    view; InputError when a view's size differs from the first's."""
    size = None
    for p in paths:
        grey, colour = load_image(p, max_pixels)
        if size is None:
            size = grey.shape[::-1]
        elif grey.shape[::-1] != size:
            raise InputError(f"{p} is {grey.shape[1]}x{grey.shape[0]}, the others {size[0]}x{size[1]}")
        yield p, grey, colour, size


def _write_corners(debug_dir, p, vis):
    import cv2
    d = Path(debug_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create the debug folder {d}: {e.strerror or e}") from e
    target = d / (Path(p).stem + "_corners.png")
    with atomic_path(target) as tmp:
        if not cv2.imwrite(str(tmp), vis):
            raise OutputError(f"cannot write {target}: OpenCV could not write the PNG")


def calibrate_chessboard(paths: Sequence[str | Path], board: tuple = (6, 9), square: float = 1.0,
                         debug_dir: str | Path | None = None,
                         max_pixels: int = DEFAULT_MAX_PIXELS,
                         model: str = "pinhole") -> BoardCalibration:
    """Chessboard calibration.

    paths: image files; board: inner corners (cols, rows), each 3 to 1000; square: side length
    (any unit, finite and positive); model "pinhole" or "fisheye" (see :func:`calibrate_views`).
    Views without a detected board are skipped and listed.
    Raises InputError for a bad board or square, when fewer than three views have a board, the
    images differ in size or OpenCV's calibration fails; OutputError when debug_dir (corner
    images) cannot be written.
    """
    import cv2
    check_model(model)
    lo, hi = BOARD_SIDES
    if len(board) != 2 or not all(isinstance(b, (int, np.integer)) and lo <= b <= hi for b in board):
        raise InputError(f"the board must have {lo} to {hi} inner corners per side, got {board}")
    if not (np.isfinite(square) and square > 0):
        raise InputError(f"the square size must be finite and positive, got {square}")
    board = (int(board[0]), int(board[1]))
    obj = np.zeros((board[0] * board[1], 3), np.float32)
    obj[:, :2] = np.mgrid[0:board[0], 0:board[1]].T.reshape(-1, 2) * square
    objpts, imgpts, used, skipped, size = [], [], [], [], None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
    for k, (p, grey, colour, size) in enumerate(board_views(paths, max_pixels)):
        ok, corners = cv2.findChessboardCorners(grey, board, cv2.CALIB_CB_ADAPTIVE_THRESH
                                                + cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            skipped.append(str(p))
            if len(used) + len(paths) - (k + 1) < 3:
                break                   # the views left cannot make three: no need to search them
            continue
        corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), crit)
        objpts.append(obj)
        imgpts.append(corners)
        used.append(str(p))
        if debug_dir is not None:
            vis = cv2.drawChessboardCorners(colour[:, :, ::-1].copy(), board, corners, ok)
            _write_corners(debug_dir, p, vis)
    if len(used) < 3:
        tried = len(used) + len(skipped)
        of = "" if tried == len(paths) else f" of the first {tried} (too few left to make three)"
        raise InputError(f"the {board[0]}x{board[1]} board was found in {len(used)} image(s){of}; "
                         "at least 3 are needed (check --board)")
    extra = {"board_width": int(board[0]), "board_height": int(board[1]),
             "square_size": float(square)}
    r = calibrate_views(objpts, imgpts, used, size, model, extra, "chessboard")
    return replace(r, skipped=skipped)

"""ChArUco calibration: ``cv2.aruco.CharucoDetector`` finds the board's inner corners by their
markers' ids, so a view that shows only part of the board still counts (a chessboard needs all
of its corners); the matched board and image points go to chessboard.calibrate_views (pinhole
or fisheye)."""

from dataclasses import replace

import numpy as np

from .chessboard import BoardCalibration, _write_corners, board_views, calibrate_views, check_model
from ..errors import InputError
from .images import DEFAULT_MAX_PIXELS

MIN_CORNERS = 6               # per view: a homography (4) with some redundancy
SQUARES = (2, 1000)           # squares per side (a 2x2 board has one inner corner)


def charuco_board(squares: tuple, square: float, marker: float, dictionary: str,
                  legacy: bool = False):
    """cv2.aruco.CharucoBoard of squares (cols, rows), square and marker sides (same unit,
    marker < square) and a predefined dictionary named as in OpenCV (``DICT_4X4_50``, case
    free; the ``DICT_`` may be left out).  legacy: the pattern of OpenCV before 4.6 (and of
    calib.io) for boards with an even number of rows.  Raises InputError."""
    import cv2
    lo, hi = SQUARES
    if len(squares) != 2 or not all(isinstance(s, (int, np.integer)) and lo <= s <= hi
                                    for s in squares):
        raise InputError(f"a ChArUco board has {lo} to {hi} squares per side, got {squares}")
    if not (np.isfinite(square) and square > 0 and np.isfinite(marker) and 0 < marker < square):
        raise InputError(f"the ChArUco square ({square}) and marker ({marker}) sides must be "
                         "finite and positive, the marker smaller than the square")
    name = str(dictionary).upper()
    name = name if name.startswith("DICT_") else "DICT_" + name
    known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and n.upper() == n)
    if name not in known:
        raise InputError(f"unknown ArUco dictionary {dictionary!r:.40}; OpenCV has "
                         f"{', '.join(known)}")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
    needed = squares[0] * squares[1] // 2
    if d.bytesList.shape[0] < needed:
        raise InputError(f"a {squares[0]}x{squares[1]} ChArUco board has {needed} markers but "
                         f"{name} holds only {d.bytesList.shape[0]}; use a larger dictionary")
    board = cv2.aruco.CharucoBoard((int(squares[0]), int(squares[1])), float(square),
                                   float(marker), d)
    board.setLegacyPattern(bool(legacy))
    return board


def detect_charuco(board, grey: np.ndarray):
    """Board corners seen in a grey image (H, W) uint8 -> (object points (N, 3), image points
    (N, 2) px, ids (N,)); N = 0 when no corner is found."""
    import cv2
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    if ids is None or len(ids) == 0:
        return np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0, int)
    obj, img = board.matchImagePoints(corners, ids)
    return obj.reshape(-1, 3), img.reshape(-1, 2), ids.ravel()


def calibrate_charuco(paths, squares: tuple = (7, 5), square: float = 1.0,
                      marker: float = 0.75, dictionary: str = "DICT_4X4_50", debug_dir=None,
                      max_pixels: int = DEFAULT_MAX_PIXELS, model: str = "pinhole",
                      legacy: bool = False) -> BoardCalibration:
    """ChArUco calibration.

    paths: image files; squares (cols, rows), square, marker, dictionary, legacy: the board (see
    :func:`charuco_board`); model "pinhole" or "fisheye".  Views with fewer than MIN_CORNERS
    corners, or with all of them on one line, are skipped and listed.  Raises InputError for a
    bad board, when fewer than three views are usable, the images differ in size or OpenCV's
    calibration fails; OutputError when debug_dir (corner images) cannot be written."""
    import cv2
    check_model(model)
    board = charuco_board(squares, square, marker, dictionary, legacy)
    objpts, imgpts, used, skipped, size = [], [], [], [], None
    for p, grey, colour, size in board_views(paths, max_pixels):
        obj, img, ids = detect_charuco(board, grey)
        if len(ids) < MIN_CORNERS or board.checkCharucoCornersCollinear(ids.reshape(-1, 1)):
            skipped.append(str(p))
            continue
        objpts.append(obj)
        imgpts.append(img)
        used.append(str(p))
        if debug_dir is not None:
            vis = cv2.aruco.drawDetectedCornersCharuco(
                colour[:, :, ::-1].copy(), img.reshape(-1, 1, 2).astype(np.float32),
                ids.reshape(-1, 1).astype(np.int32))
            _write_corners(debug_dir, p, vis)
    if len(used) < 3:
        raise InputError(f"the {squares[0]}x{squares[1]} ChArUco board ({dictionary}) showed "
                         f"{MIN_CORNERS} or more corners in {len(used)} image(s); at least 3 are "
                         "needed (check --charuco, --dictionary, --legacy-pattern)")
    extra = {"charuco_squares_x": int(squares[0]), "charuco_squares_y": int(squares[1]),
             "square_size": float(square), "marker_size": float(marker),
             "charuco_dictionary": str(dictionary).upper(),
             "corners_per_view": [len(o) for o in objpts]}
    r = calibrate_views(objpts, imgpts, used, size, model, extra, "ChArUco")
    return replace(r, skipped=skipped)

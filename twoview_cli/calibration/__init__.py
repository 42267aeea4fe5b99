"""The calibration family, one import point: ``Calibration`` (K, distortion, size; validated,
scaled, undistorting) in model.py, file reading and writing in files.py, ``load_image`` in
images.py, the chessboard, ChArUco and fisheye calibrations in chessboard.py, charuco.py and
fisheye.py, the intrinsics' uncertainty (dx_n/dk) in uncertainty.py.  Pixel convention is OpenCV's: the centre of the
top-left pixel is (0, 0).
"""

import importlib

#: Where each name lives: imported on first use, so that ``twoview --help`` (which needs only
#: images.py's constants) does not import numpy (PEP 562).
_HOMES = {"Calibration": "model", "distortion_text": "model", "mean_focal_px": "model", "KEYS": "files",
          "calibration_from_values": "files", "read_calibration": "files",
          "write_calibration": "files", "ChessboardCalibration": "chessboard",
          "calibrate_chessboard": "chessboard", "DEFAULT_MAX_PIXELS": "images",
          "MIN_SIDE": "images", "load_image": "images"}

__all__ = sorted(_HOMES)


def __getattr__(name):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_HOMES])

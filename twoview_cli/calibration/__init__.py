"""The calibration family, one import point: ``Calibration`` (K, distortion, size; validated,
scaled, undistorting) in model.py, file reading and writing in files.py, ``load_image`` in
images.py, the chessboard, ChArUco and fisheye calibrations in chessboard.py, charuco.py and
fisheye.py, the intrinsics' uncertainty (dx_n/dk) in uncertainty.py.  Pixel convention is OpenCV's: the centre of the
top-left pixel is (0, 0).
"""

from .model import Calibration, distortion_text
from .files import KEYS, calibration_from_values, read_calibration, write_calibration
from .chessboard import ChessboardCalibration, calibrate_chessboard
from .images import DEFAULT_MAX_PIXELS, MIN_SIDE, load_image

__all__ = ["Calibration", "ChessboardCalibration", "DEFAULT_MAX_PIXELS", "KEYS", "MIN_SIDE",
           "calibrate_chessboard", "calibration_from_values", "distortion_text", "load_image",
           "read_calibration", "write_calibration"]

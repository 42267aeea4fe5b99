"""Camera: the one import point for calibrations and images.

``Calibration`` (K, distortion, size; validated, scaled, undistorting) lives in
calibration.py, file reading and writing in calibration_io.py, ``load_image`` in images.py and
the chessboard calibration in chessboard.py.  Pixel convention is OpenCV's: the centre of the
top-left pixel is (0, 0).
"""

from .calibration import Calibration, distortion_text
from .calibration_io import KEYS, calibration_from_values, read_calibration, write_calibration
from .chessboard import ChessboardCalibration, calibrate_chessboard
from .images import DEFAULT_MAX_PIXELS, MIN_SIDE, load_image

__all__ = ["Calibration", "ChessboardCalibration", "DEFAULT_MAX_PIXELS", "KEYS", "MIN_SIDE",
           "calibrate_chessboard", "calibration_from_values", "distortion_text", "load_image",
           "read_calibration", "write_calibration"]

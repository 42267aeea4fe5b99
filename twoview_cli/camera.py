"""Camera calibration: K, distortion and image size; OpenCV FileStorage / JSON read and write;
scaling to a resized image; undistorting pixel coordinates to calibrated ``_n`` coordinates;
chessboard calibration.

Pixel convention is OpenCV's: the centre of the top-left pixel is (0, 0).
"""

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import CalibrationError, ImageError, InputError
from .fileio import atomic_path

KEYS = {  # canonical key -> accepted spellings (OpenCV's calibration sample, then older ones)
    "camera_matrix": ("camera_matrix", "Camera_Matrix", "K"),
    "distortion_coefficients": ("distortion_coefficients", "Distortion_Coefficients", "dist"),
    "image_width": ("image_width", "image_Width", "width"),
    "image_height": ("image_height", "image_Height", "height"),
}


@dataclass(frozen=True)
class Calibration:
    """Pinhole camera with OpenCV distortion.  K (3, 3); dist (k,) in OpenCV order; size in px."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def focal_px(self):
        """(fx, fy) in pixels."""
        return float(self.K[0, 0]), float(self.K[1, 1])

    def scaled_to(self, width, height):
        """The calibration of the same camera for an image uniformly resized to (width, height).

        Raises InputError if the aspect ratio differs (cropped or non-uniformly resized image).
        """
        if (width, height) == (self.width, self.height):
            return self
        sx, sy = width / self.width, height / self.height
        if abs(sx - sy) * max(self.width, self.height) > 1.0:
            raise InputError(f"image is {width}x{height} but the calibration is for "
                             f"{self.width}x{self.height}, and not by a uniform resize; "
                             "use the calibration of this image size")
        S = np.diag([sx, sy, 1.0])
        K = S @ self.K
        # pixel centres: x' + 0.5 = s (x + 0.5)
        K[0, 2] += 0.5 * (sx - 1)
        K[1, 2] += 0.5 * (sy - 1)
        return replace(self, K=K, width=int(width), height=int(height))

    def undistort(self, x_px):
        """Pixel coordinates (N, 2) -> calibrated coordinates ``_n`` (N, 2) (K^-1, undistorted)."""
        import cv2
        x = np.ascontiguousarray(x_px, dtype=np.float64).reshape(-1, 1, 2)
        if len(x) == 0:
            return np.zeros((0, 2))
        return cv2.undistortPoints(x, self.K, self.dist).reshape(-1, 2)

    def to_dict(self):
        d = {"image_width": self.width, "image_height": self.height,
             "camera_matrix": self.K.tolist(), "distortion_coefficients": self.dist.tolist()}
        d.update(self.extra)
        return d


def _pick(get, canonical, path):
    for key in KEYS[canonical]:
        v = get(key)
        if v is not None:
            return v
    raise CalibrationError(f"{path}: missing key '{canonical}' (also accepted: "
                           f"{', '.join(KEYS[canonical][1:])})")


def _from_getter(get, path):
    try:
        K = np.asarray(_pick(get, "camera_matrix", path), dtype=float).reshape(3, 3)
        dist = np.asarray(_pick(get, "distortion_coefficients", path), dtype=float).ravel()
        w = int(_pick(get, "image_width", path))
        h = int(_pick(get, "image_height", path))
    except (TypeError, ValueError) as e:
        raise CalibrationError(f"{path}: malformed calibration value ({e})") from e
    if not (np.isfinite(K).all() and np.isfinite(dist).all()) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise CalibrationError(f"{path}: camera_matrix must be finite with positive focal lengths")
    if dist.size not in (0, 4, 5, 8, 12, 14) or w <= 0 or h <= 0:
        raise CalibrationError(f"{path}: distortion must have 4, 5, 8, 12 or 14 coefficients "
                               "and the image size must be positive")
    return Calibration(K, dist, w, h)


def read_calibration(path):
    """Read a calibration: OpenCV FileStorage YAML/XML (``twoview calib`` or OpenCV's sample
    keys, or the older capitalised ones) or plain JSON with the same keys.  -> Calibration."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"calibration file {path} does not exist")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise CalibrationError(f"{path}: not valid JSON ({e})") from e
        if not isinstance(data, dict):
            raise CalibrationError(f"{path}: expected a JSON object with calibration keys")
        return _from_getter(data.get, path)
    import cv2
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as e:
        raise CalibrationError(f"{path}: not a readable OpenCV FileStorage file") from e
    if not fs.isOpened():
        raise CalibrationError(f"{path}: not a readable OpenCV FileStorage file")

    def get(key):
        node = fs.getNode(key)
        if node.empty():
            return None
        if node.isSeq():
            return [node.at(i).real() for i in range(node.size())]
        if node.isMap():
            return node.mat()
        return node.string() if node.isString() else node.real()

    try:
        return _from_getter(get, path)
    finally:
        fs.release()


def write_calibration(path, calib):
    """Write OpenCV FileStorage YAML with the keys of OpenCV's calibration sample, atomically."""
    import cv2
    with atomic_path(path) as tmp:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        fs.write("image_width", int(calib.width))
        fs.write("image_height", int(calib.height))
        fs.write("camera_matrix", np.asarray(calib.K, dtype=np.float64))
        fs.write("distortion_coefficients", np.asarray(calib.dist, dtype=np.float64).reshape(-1, 1))
        for key, value in calib.extra.items():
            fs.write(key, np.asarray(value, dtype=np.float64).reshape(-1, 1)
                     if isinstance(value, (list, tuple, np.ndarray)) else value)
        fs.release()


def load_image(path):
    """Read an image (8/16-bit, grey or colour).  -> (grey uint8 (H, W), colour uint8 (H, W, 3)).

    Raises ImageError when the file is missing or cannot be decoded.
    """
    import cv2
    path = Path(path)
    if not path.is_file():
        raise ImageError(f"image {path} does not exist")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise ImageError(f"image {path} cannot be decoded (corrupt or unsupported format)")
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    elif img.dtype != np.uint8:
        raise ImageError(f"image {path} has unsupported pixel type {img.dtype}")
    if img.ndim == 2:
        colour = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        colour = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    else:
        colour = img[:, :, :3]
    grey = cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY)
    return grey, colour[:, :, ::-1].copy()      # colour as RGB


@dataclass(frozen=True)
class ChessboardCalibration:
    """Result of :func:`calibrate_chessboard`."""

    calibration: Calibration
    rms_px: float
    per_view_errors: dict          # image path -> RMS reprojection error (px)
    skipped: list                  # image paths where the board was not found
    std_intrinsics: dict           # fx, fy, cx, cy, k1.. -> standard deviation


def calibrate_chessboard(paths, board=(6, 9), square=1.0, debug_dir=None):
    """Chessboard calibration: detection, sub-pixel refinement, ``cv2.calibrateCameraExtended``.

    paths: image files; board: inner corners (cols, rows); square: side length (any unit).
    Views without a detected board are skipped and listed.  Raises InputError when fewer than
    three views have a board or the images differ in size.
    """
    import cv2
    obj = np.zeros((board[0] * board[1], 3), np.float32)
    obj[:, :2] = np.mgrid[0:board[0], 0:board[1]].T.reshape(-1, 2) * square
    objpts, imgpts, used, skipped, size = [], [], [], [], None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
    for p in paths:
        grey, colour = load_image(p)
        if size is None:
            size = grey.shape[::-1]
        elif grey.shape[::-1] != size:
            raise InputError(f"{p} is {grey.shape[1]}x{grey.shape[0]}, the others {size[0]}x{size[1]}")
        ok, corners = cv2.findChessboardCorners(grey, board, cv2.CALIB_CB_ADAPTIVE_THRESH
                                                + cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            skipped.append(str(p))
            continue
        corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), crit)
        objpts.append(obj)
        imgpts.append(corners)
        used.append(str(p))
        if debug_dir is not None:
            vis = cv2.drawChessboardCorners(colour[:, :, ::-1].copy(), board, corners, ok)
            Path(debug_dir).mkdir(parents=True, exist_ok=True)
            with atomic_path(Path(debug_dir) / (Path(p).stem + "_corners.png")) as tmp:
                cv2.imwrite(str(tmp), vis)
    if len(used) < 3:
        raise InputError(f"the {board[0]}x{board[1]} board was found in {len(used)} image(s); "
                         "at least 3 are needed (check --board)")
    rms, K, dist, _, _, std_in, _, per_view = cv2.calibrateCameraExtended(
        objpts, imgpts, size, None, None)
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
    std = {k: float(v) for k, v in zip(names, std_in.ravel())}
    per_view = {p: float(e) for p, e in zip(used, per_view.ravel())}
    extra = {"avg_reprojection_error": float(rms),
             "per_view_reprojection_errors": [per_view[p] for p in used],
             "board_width": int(board[0]), "board_height": int(board[1]),
             "square_size": float(square), "nr_of_frames": len(used)}
    calib = Calibration(K, dist.ravel(), int(size[0]), int(size[1]), extra)
    return ChessboardCalibration(calib, float(rms), per_view, skipped, std)

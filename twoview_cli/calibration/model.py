"""Calibration: K, distortion and image size of one camera, validated on construction;
scaling to a resized image; undistorting pixel coordinates to calibrated ``_n`` coordinates.

Pixel convention is OpenCV's: the centre of the top-left pixel is (0, 0).  Every way a
calibration can be wrong (shapes, non-finite values, focal lengths, principal point, image
size, a distortion that cannot be inverted over the image) raises CalibrationError naming the
source file and the reason in one line.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from . import fisheye
from ..errors import CalibrationError, InputError, ShapeError

MODELS = ("pinhole", "fisheye")            # camera_model in the files; pinhole when absent
DIST_SIZES = (0, 4, 5, 8, 12, 14)          # the lengths OpenCV accepts (0: no distortion)
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tx", "ty")
MAX_SIDE_PX = 1_000_000                    # image sides beyond this are not a camera
FOCAL_RANGE = (0.05, 1000.0)               # focal length / longest image side
MAX_TAN = 10.0                             # |x_n| over the image: within ~84 deg of the axis
RADIAL_SCALE = (1 / 3, 2.0)                # distorted / undistorted radius (fisheye: angle)
ROUND_TRIP_PX = 0.1                        # re-distorting an undistorted point lands this close
_CRITERIA = (3, 100, 1e-9)                 # cv2.TERM_CRITERIA_COUNT + EPS, 100 iterations, px


def _int_size(value, name, where):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise CalibrationError(f"{where}: {name} must be a number of pixels, got {value!r:.40}")
    try:
        v = float(value)
    except OverflowError:
        v = float("inf")
    if not np.isfinite(v) or v != int(v) or not 1 <= v <= MAX_SIDE_PX:
        raise CalibrationError(f"{where}: {name} must be a whole number of pixels between 1 and "
                               f"{MAX_SIDE_PX}, got {value!r:.40}")
    return int(v)


def _float_array(value, name, where):
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        raise CalibrationError(f"{where}: {name} must hold numbers only ({e})") from e
    if not np.isfinite(a).all():
        raise CalibrationError(f"{where}: {name} holds non-finite values (NaN or infinity)")
    return a


def distortion_text(dist: np.ndarray, model: str = "pinhole") -> str:
    """``k1=-0.05, k2=0.1, ...`` for messages."""
    names = fisheye.NAMES if model == "fisheye" else DIST_NAMES
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(names, np.ravel(dist))) or "none"


@dataclass(frozen=True)
class Calibration:
    """Camera: K (3, 3), lens distortion, size in px.  ``model`` "pinhole" (OpenCV's Brown
    distortion: dist (k,) in OpenCV order, k in (0, 4, 5, 8, 12, 14)) or "fisheye" (OpenCV's
    fisheye model, see fisheye.py: dist = k1..k4, exactly 4).  ``source`` names where it came
    from (for messages); ``warnings`` are lines the caller should show (e.g. a missing distortion key).  ``std``:
    standard deviations of the intrinsics (fx, fy, cx, cy, then the distortion coefficients,
    any leading part of them; ``intrinsics_std`` in the files, as cv2.calibrateCameraExtended
    gives them), or None when unknown.

    Raises CalibrationError on construction when any part is invalid."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    extra: dict = field(default_factory=dict, compare=False)
    source: str = field(default="", compare=False)
    warnings: tuple = field(default=(), compare=False)
    std: np.ndarray | None = field(default=None, compare=False)
    model: str = "pinhole"

    def __post_init__(self):
        where = self.source or "calibration"
        if self.model not in MODELS:
            raise CalibrationError(f"{where}: camera_model must be one of {', '.join(MODELS)}, "
                                   f"got {self.model!r:.40}")
        w = _int_size(self.width, "image_width", where)
        h = _int_size(self.height, "image_height", where)
        K = _float_array(self.K, "camera_matrix", where)
        if K.shape != (3, 3):
            shape = "x".join(map(str, K.shape)) or "a scalar"
            raise CalibrationError(f"{where}: camera_matrix must be 3x3, got {shape}")
        dist = _float_array(self.dist, "distortion_coefficients", where)
        if dist.ndim > 2 or (dist.ndim == 2 and min(dist.shape) > 1):
            raise CalibrationError(f"{where}: distortion_coefficients must be a vector, got "
                                   f"{'x'.join(map(str, dist.shape))}")
        dist = dist.ravel()
        if self.model == "fisheye" and dist.size != fisheye.N_COEFFS:
            raise CalibrationError(f"{where}: a fisheye calibration needs exactly 4 "
                                   f"distortion_coefficients (k1..k4), got {dist.size}")
        if dist.size not in DIST_SIZES:
            raise CalibrationError(f"{where}: distortion_coefficients has {dist.size} values; "
                                   "OpenCV accepts 4, 5, 8, 12 or 14")
        for name, value in (("K", K), ("dist", dist), ("width", w), ("height", h)):
            object.__setattr__(self, name, value)
        if self.std is not None:
            std = _float_array(self.std, "intrinsics_std", where).ravel()
            if std.size > 4 + dist.size or np.any(std < 0):
                raise CalibrationError(f"{where}: intrinsics_std must hold at most {4 + dist.size} "
                                       "non-negative values (fx, fy, cx, cy, then the distortion)")
            object.__setattr__(self, "std", std)
        self._check_intrinsics(where)
        if np.any(dist != 0) or self.model == "fisheye":
            self._check_distortion(where)

    def _check_intrinsics(self, where):
        K, w, h = self.K, self.width, self.height
        fx, fy = K[0, 0], K[1, 1]
        if not (fx > 0 and fy > 0):
            raise CalibrationError(f"{where}: focal lengths must be positive, got fx={fx:.6g}, "
                                   f"fy={fy:.6g}")
        lo, hi = (r * max(w, h) for r in FOCAL_RANGE)
        if not (lo <= fx <= hi and lo <= fy <= hi):
            raise CalibrationError(f"{where}: focal lengths fx={fx:.6g}, fy={fy:.6g} px are not "
                                   f"plausible for a {w}x{h} image (expected {lo:.4g} to {hi:.4g})")
        if K[1, 0] != 0 or not np.allclose(K[2], (0, 0, 1), rtol=0, atol=1e-9):
            raise CalibrationError(f"{where}: camera_matrix must be [[fx, 0, cx], [0, fy, cy], "
                                   f"[0, 0, 1]], got rows 2-3 {K[1:].tolist()}")
        if abs(K[0, 1]) > 1e-6 * fx:
            raise CalibrationError(f"{where}: camera_matrix has skew K[0,1]={K[0, 1]:.6g}, which "
                                   "OpenCV's undistortion ignores; give a skew-free calibration")
        cx, cy = K[0, 2], K[1, 2]
        if not (-0.5 * w <= cx <= 1.5 * w and -0.5 * h <= cy <= 1.5 * h):
            raise CalibrationError(f"{where}: principal point ({cx:.6g}, {cy:.6g}) lies far "
                                   f"outside the {w}x{h} image")

    def _check_distortion(self, where, n=17):
        """The distortion must be invertible over the whole image: undistorting an n x n grid
        over the image (corners included) converges (round trip < ROUND_TRIP_PX), keeps the
        grid's order (no fold), stays within MAX_TAN of the axis and scales the radius (for a
        fisheye: the angle off the axis) by no more than RADIAL_SCALE."""
        if self.model == "fisheye":
            bad = fisheye.angle_problem(self.K, self.dist, self.width, self.height,
                                        float(np.arctan(MAX_TAN)))
            if bad:
                text = distortion_text(self.dist, "fisheye")
                raise CalibrationError(f"{where}: the fisheye lens ({text}) {bad}")
        u, v = np.meshgrid(np.linspace(-0.5, self.width - 0.5, n),
                           np.linspace(-0.5, self.height - 0.5, n))
        px = np.column_stack([u.ravel(), v.ravel()])
        xn = self.undistort(px)
        X, Y = xn[:, 0].reshape(n, n), xn[:, 1].reshape(n, n)
        bad = None
        if not (np.all(np.diff(X, axis=1) > 0) and np.all(np.diff(Y, axis=0) > 0)):
            bad = "folds the image over (points change order)"
        elif np.abs(xn).max() > MAX_TAN:
            bad = f"maps image points beyond {np.degrees(np.arctan(MAX_TAN)):.0f} deg off the axis"
        else:
            s = self._radial_scale(px, xn)
            if s.size and not (RADIAL_SCALE[0] <= s.min() and s.max() <= RADIAL_SCALE[1]):
                bad = (f"scales image radii by {s.min():.3g} to {s.max():.3g} (a lens stays "
                       f"within {RADIAL_SCALE[0]:.3g} to {RADIAL_SCALE[1]:.3g})")
        if bad:
            raise CalibrationError(f"{where}: the {self.model} distortion "
                                   f"({distortion_text(self.dist, self.model)}) {bad}; "
                                   "check distortion_coefficients")

    def _radial_scale(self, px, xn):
        """Distorted over undistorted radius (fisheye: theta_d / theta) away from the axis."""
        if self.model == "fisheye":
            s = fisheye.angle_ratio(px, xn, self.K)
            return s[np.isfinite(s)]
        rd = np.hypot((px[:, 0] - self.K[0, 2]) / self.K[0, 0], (px[:, 1] - self.K[1, 2]) / self.K[1, 1])
        r = np.hypot(xn[:, 0], xn[:, 1])
        ok = (r > 1e-9) & (rd > 1e-9)
        return rd[ok] / r[ok]

    @property
    def focal_px(self) -> tuple:
        """(fx, fy) in pixels."""
        return float(self.K[0, 0]), float(self.K[1, 1])

    def scaled_to(self, width: int, height: int) -> "Calibration":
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
        std = None
        if self.std is not None:                 # fx, cx scale with sx; fy, cy with sy
            std = self.std * np.r_[[sx, sy, sx, sy], np.ones(max(self.std.size - 4, 0))][: self.std.size]
        return replace(self, K=K, width=int(width), height=int(height), std=std)

    def undistort(self, x_px: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) -> calibrated coordinates ``_n`` (N, 2) (K^-1, undistorted).

        Iterates OpenCV's undistortion (cv2.fisheye's for a fisheye) to convergence and checks
        it: re-distorting the result (cv2.projectPoints, cv2.fisheye.distortPoints) must land
        within ROUND_TRIP_PX of every finite input point, else CalibrationError naming the
        distortion.  Non-finite inputs give non-finite outputs.
        """
        import cv2
        x = np.ascontiguousarray(x_px, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 2:
            raise ShapeError("x_px", "(N, 2)", x.shape)
        if len(x) == 0:
            return np.zeros((0, 2))
        fish = self.model == "fisheye"
        if fish:
            xn = fisheye.undistort_points(x, self.K, self.dist)
        else:
            eye = np.eye(3)
            xn = cv2.undistortPoints(x.reshape(-1, 1, 2), self.K, self.dist, None, eye, eye,
                                     _CRITERIA).reshape(-1, 2)
            if not np.any(self.dist != 0):
                return xn
        fin = np.isfinite(x).all(1)
        out = fin & ~np.isfinite(xn).all(1)
        err = np.zeros(len(x))
        good = fin & ~out
        if good.any():
            if fish:
                back = fisheye.distort_points(xn[good], self.K, self.dist)
            else:
                obj = np.column_stack([xn[good], np.ones(good.sum())])
                back, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), self.K, self.dist)
            err[good] = np.linalg.norm(back.reshape(-1, 2) - x[good], axis=1)
        failed = out | ~(err <= ROUND_TRIP_PX)
        if failed.any():
            where = self.source or "calibration"
            worst = np.nanmax(np.where(out, np.inf, err)[failed])
            raise CalibrationError(
                f"{where}: the undistortion does not converge for {int(failed.sum())} of "
                f"{len(x)} points (round-trip error up to {worst:.3g} px): the {self.model} distortion "
                f"({distortion_text(self.dist, self.model)}) cannot be inverted; check distortion_coefficients")
        return xn

    def to_dict(self) -> dict:
        """The calibration's keys (as in the files) with JSON types."""
        d = {"camera_model": self.model, "image_width": self.width, "image_height": self.height,
             "camera_matrix": self.K.tolist(), "distortion_coefficients": self.dist.tolist()}
        if self.std is not None:
            d["intrinsics_std"] = self.std.tolist()
        d.update(self.extra)
        return d


def mean_focal_px(cal1: Calibration, cal2: Calibration) -> float:
    """The mean of both cameras' fx and fy, pixels (converts pixel thresholds to focal units)."""
    return 0.25 * (sum(cal1.focal_px) + sum(cal2.focal_px))

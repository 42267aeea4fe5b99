"""Reading and writing calibration files: OpenCV FileStorage (YAML / XML, also OpenCV's JSON)
and plain JSON with the same keys.

Every way of failing to read one is a CalibrationError (an InputError) naming the file and
the reason in one line; every write is atomic and read back before it is renamed into place.
"""

import json
import re
from pathlib import Path

import numpy as np

from .model import Calibration
from ..errors import CalibrationError, OutputError
from ..fileio import atomic_path, write_synced

KEYS = {  # canonical key -> accepted spellings (OpenCV's calibration sample, then older ones)
    "camera_matrix": ("camera_matrix", "Camera_Matrix", "K"),
    "distortion_coefficients": ("distortion_coefficients", "Distortion_Coefficients", "dist"),
    "image_width": ("image_width", "image_Width", "width"),
    "image_height": ("image_height", "image_Height", "height"),
    "intrinsics_std": ("intrinsics_std",),
    "camera_model": ("camera_model",),
}
MAX_FILE_BYTES = 16 * 2 ** 20      # a calibration is a few kB; refuse to parse anything huge
MAX_DEPTH = 6                      # nesting of the values read (a matrix needs 3)
MAX_ELEMENTS = 10_000              # values in one sequence


def _pick(values, canonical):
    for key in KEYS[canonical]:
        v = values.get(key)
        if v is not None:
            return v
    return None


def _missing(canonical, path):
    return CalibrationError(f"{path}: missing key '{canonical}' (also accepted: "
                            f"{', '.join(KEYS[canonical][1:])})")


def _matrix(value, name, path):
    """A matrix given as nested lists, a flat list (vectors), or a map with rows, cols and
    data (OpenCV's ``!!opencv-matrix``) -> float array."""
    if isinstance(value, dict):
        if "data" not in value:
            raise CalibrationError(f"{path}: {name} is a map without 'data'")
        data = value["data"]
        if not isinstance(data, list):
            raise CalibrationError(f"{path}: {name} data must be a list of numbers")
        rows, cols = value.get("rows"), value.get("cols")
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (rows, cols)):
            raise CalibrationError(f"{path}: {name} needs whole-number 'rows' and 'cols'")
        if rows * cols != len(data):
            raise CalibrationError(f"{path}: {name} says rows x cols = {rows}x{cols} but holds "
                                   f"{len(data)} values")
        a = _numbers(data, name, path)
        if a.ndim != 1:
            raise CalibrationError(f"{path}: {name} data must be a flat list of numbers")
        return a.reshape(rows, cols)
    if isinstance(value, (list, int, float)) and not isinstance(value, bool):
        return _numbers(value, name, path)
    raise CalibrationError(f"{path}: {name} must be a matrix of numbers, got {type(value).__name__}")


def _numbers(value, name, path):
    def bad(x):
        return isinstance(x, (bool, str, dict)) or x is None
    flat = value if isinstance(value, list) else [value]
    while flat and all(isinstance(x, list) for x in flat):
        flat = [y for x in flat for y in x]
    if any(isinstance(x, list) or bad(x) for x in flat):
        raise CalibrationError(f"{path}: {name} must hold numbers only, in a rectangular layout")
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        raise CalibrationError(f"{path}: {name} must be a rectangular matrix of numbers "
                               f"({_one_line(e)})") from e


def _one_line(e):
    return " ".join(str(e).split())


def calibration_from_values(values: dict, path: str | Path) -> Calibration:
    """A Calibration from a mapping of the file's keys (JSON types) -> validated Calibration.
    ``camera_model`` "pinhole" (also when absent) or "fisheye".  A missing distortion reads as
    none for a pinhole, with a line in ``warnings``; a fisheye needs its 4 coefficients."""
    K = _pick(values, "camera_matrix")
    w = _pick(values, "image_width")
    h = _pick(values, "image_height")
    for v, key in ((K, "camera_matrix"), (w, "image_width"), (h, "image_height")):
        if v is None:
            raise _missing(key, path)
    model = _pick(values, "camera_model")
    model = "pinhole" if model is None else model
    if not isinstance(model, str):
        raise CalibrationError(f"{path}: camera_model must be the text 'pinhole' or 'fisheye', "
                               f"got {type(model).__name__}")
    d = _pick(values, "distortion_coefficients")
    warnings = ()
    if d is None and model == "fisheye":
        raise CalibrationError(f"{path}: a fisheye calibration needs distortion_coefficients "
                               "(k1..k4); write 0 0 0 0 for an equidistant lens")
    if d is None:
        d = np.zeros(5)
        warnings = (f"{path}: no distortion_coefficients; assuming no lens distortion",)
    else:
        d = _matrix(d, "distortion_coefficients", path)
    std = _pick(values, "intrinsics_std")
    return Calibration(K=_matrix(K, "camera_matrix", path), dist=d, width=w, height=h,
                       source=str(path), warnings=warnings, model=model,
                       std=None if std is None else _matrix(std, "intrinsics_std", path))


def _cv_reason(e):
    """One line from an OpenCV exception (FileStorage raises SystemError chaining cv2.error)."""
    msg = str(e.__cause__ or e.__context__ or e) if isinstance(e, SystemError) else str(e)
    m = re.search(r"in function '[^']*?\((\d+)\): (.*?)'\s*$", msg, re.S)
    if m:
        return f"line {m.group(1)}: {_one_line(m.group(2))}"
    m = re.search(r"error: \(-?\d+:([^)]*)\) (.*?) in function", msg, re.S)
    if m:
        return _one_line(f"{m.group(1)}: {m.group(2)}")
    return _one_line(msg)[:200] or type(e).__name__


def _node(node, path, depth=0):
    """A cv2.FileNode -> None, int, float, str, list or dict."""
    if depth > MAX_DEPTH:
        raise CalibrationError(f"{path}: values nested more than {MAX_DEPTH} deep")
    if node.empty() or node.isNone():
        return None
    if node.isMap():
        keys = node.keys()
        if len(keys) > MAX_ELEMENTS:
            raise CalibrationError(f"{path}: a map with {len(keys)} keys is not a calibration")
        return {k: _node(node.getNode(k), path, depth + 1) for k in keys}
    if node.isSeq():
        if node.size() > MAX_ELEMENTS:
            raise CalibrationError(f"{path}: a sequence of {node.size()} values is not a calibration")
        return [_node(node.at(i), path, depth + 1) for i in range(node.size())]
    if node.isString():
        return node.string()
    if node.isInt():
        return int(node.real())
    return float(node.real())


def _opencv_errors() -> tuple[type, ...]:
    """What OpenCV's FileStorage raises on bad input: cv2.error, or SystemError chaining one
    (OpenCV 5's parser); callers re-raise a SystemError that chains anything else
    (_from_opencv)."""
    import cv2
    return cv2.error, SystemError


def _from_opencv(e: BaseException) -> bool:
    """True for an OpenCV error, or a SystemError raised around one."""
    import cv2
    return isinstance(e, cv2.error) or isinstance(e.__cause__ or e.__context__, cv2.error)


def _read_filestorage(path):
    import cv2
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except _opencv_errors() as e:
        if not _from_opencv(e):
            raise
        raise CalibrationError(f"{path}: not a readable OpenCV FileStorage (YAML/XML) file "
                               f"({_cv_reason(e)})") from e
    try:
        if not fs.isOpened():
            raise CalibrationError(f"{path}: not a readable OpenCV FileStorage (YAML/XML) file")
        values = {}
        for spellings in KEYS.values():
            for key in spellings:
                values[key] = _node(fs.getNode(key), path)
        return values
    except _opencv_errors() as e:
        if not _from_opencv(e):
            raise
        raise CalibrationError(f"{path}: unreadable calibration value ({_cv_reason(e)})") from e
    finally:
        fs.release()


def _read_json(path):
    try:
        data = json.loads(path.read_bytes())
    except OSError as e:
        raise CalibrationError(f"{path}: cannot be read ({e.strerror or e})") from e
    except (ValueError, RecursionError) as e:     # RecursionError: nesting too deep
        reason = "nested too deeply" if isinstance(e, RecursionError) else _one_line(e)[:200]
        raise CalibrationError(f"{path}: not valid JSON ({reason})") from e
    if not isinstance(data, dict):
        raise CalibrationError(f"{path}: expected a JSON object with calibration keys, got "
                               f"{type(data).__name__}")
    return data


def read_calibration(path: str | Path) -> Calibration:
    """Read a calibration: OpenCV FileStorage YAML/XML (``twoview calib`` or OpenCV's sample
    keys, or the older capitalised ones) or plain JSON (``.json``) with the same keys.

    Raises CalibrationError (one line: the file and the reason) for a missing, unreadable or
    unparsable file, missing keys, or any invalid value (see Calibration)."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise CalibrationError(f"calibration file {path} does not exist"
                               if not path.exists() else f"{path}: cannot be read ({e.strerror})") from e
    if not path.is_file():
        raise CalibrationError(f"calibration file {path} is not a regular file")
    if size == 0:
        raise CalibrationError(f"{path}: the calibration file is empty")
    if size > MAX_FILE_BYTES:
        raise CalibrationError(f"{path}: {size / 2 ** 20:.0f} MiB is too large for a calibration file")
    values = _read_json(path) if path.suffix.lower() == ".json" else _read_filestorage(path)
    return calibration_from_values(values, path)


def _json_value(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v.item() if isinstance(v, np.generic) else v


def _write_filestorage(tmp, calib):
    import cv2
    fmt = cv2.FILE_STORAGE_FORMAT_XML if tmp.suffix.lower() == ".xml" else cv2.FILE_STORAGE_FORMAT_YAML
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | fmt)
    try:
        if not fs.isOpened():
            raise OutputError(f"OpenCV cannot open {tmp} for writing")
        fs.write("camera_model", calib.model)
        fs.write("image_width", int(calib.width))
        fs.write("image_height", int(calib.height))
        fs.write("camera_matrix", np.asarray(calib.K, dtype=np.float64))
        fs.write("distortion_coefficients", np.asarray(calib.dist, dtype=np.float64).reshape(-1, 1))
        if calib.std is not None:
            fs.write("intrinsics_std", np.asarray(calib.std, dtype=np.float64).reshape(-1, 1))
        for key, value in calib.extra.items():
            fs.write(key, np.asarray(value, dtype=np.float64).reshape(-1, 1)
                     if isinstance(value, (list, tuple, np.ndarray)) else _json_value(value))
    finally:
        fs.release()


def write_calibration(path: str | Path, calib: Calibration) -> None:
    """Write a calibration atomically: JSON when the suffix is ``.json``, OpenCV FileStorage
    XML for ``.xml`` and YAML otherwise, with the keys of OpenCV's calibration sample.

    The file is read back before it is renamed into place; any failure (disk full, an
    unwritable folder) raises OutputError and leaves no file."""
    path = Path(path)
    with atomic_path(path) as tmp:
        try:
            if path.suffix.lower() == ".json":
                d = {k: _json_value(v) for k, v in calib.to_dict().items()}
                write_synced(tmp, json.dumps(d, indent=2, allow_nan=False) + "\n")
            else:
                _write_filestorage(tmp, calib)
        except (ValueError, TypeError) as e:
            raise OutputError(f"cannot write {path}: {_one_line(e)}") from e
        except OutputError:
            raise
        except OSError as e:
            raise OutputError(f"cannot write {path}: {e.strerror or e}") from e
        except _opencv_errors() as e:       # cv2.error / SystemError out of FileStorage
            if not _from_opencv(e):
                raise
            raise OutputError(f"cannot write {path}: {_cv_reason(e)}") from e
        try:
            back = read_calibration(tmp)
        except CalibrationError as e:
            raise OutputError(f"cannot write {path}: the written file does not read back "
                              f"({str(e).replace(str(tmp) + ': ', '')})") from e
        if not (back.model == calib.model and back.width == calib.width and back.height == calib.height
                and np.array_equal(back.K, calib.K) and back.dist.size == calib.dist.size
                and np.array_equal(back.dist, calib.dist)):
            raise OutputError(f"cannot write {path}: the written file reads back different values")

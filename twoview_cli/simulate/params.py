"""Experiment parameters: the Section V scene defaults, reading ``--set KEY=VALUE`` text into
the type of each default, range checks, and the scene keyword arguments of make_scene."""

import math
import re
from typing import Any

import numpy as np

from ..errors import InputError
from ..tables import format_cell

#: The scene parameters of Sec. V ("unless stated otherwise").
SCENE_DEFAULTS = dict(object_size=10.0, object_distance=11.0, image_size=2.0, resolution=256,
                      rounding=True)

#: Parameters that must be > 0 (scalars or every element of a list).
_POSITIVE = {"object_size", "object_distance", "image_size", "t_norm", "t_norms", "xz_norm",
             "delta_z", "reference_image_size", "reference_object_distance"}
#: Integer parameters and their minimum.
_INT_MIN = {"trials": 1, "n_points": 8, "resolution": 2, "n_directions": 2, "m_values": 1,
            "n_points_table2": 8, "n_points_table3": 8, "n_points_table4": 8}
#: Upper bounds that keep a run finite (a typo such as trials=1e9 is an input error, not a hang).
_MAX = {"trials": 10 ** 6, "n_points": 10 ** 6, "resolution": 2 ** 30, "n_directions": 10 ** 4,
        "m_values": 30, "n_points_table2": 10 ** 6, "n_points_table3": 10 ** 6,
        "n_points_table4": 10 ** 6}
#: Longest sweep list accepted.
_MAX_LIST = 10 ** 4
#: Largest magnitude of any real parameter, and smallest positive one (scene units are those of
#: the focal length; beyond these the projections overflow or underflow double precision).
_MAX_MAGNITUDE = 1e9
_MIN_POSITIVE = 1e-9


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise InputError(f"{text!r} is not a comma-separated list of numbers") from None


def _parse_list(text: str, integer: bool) -> list[float]:
    """``a,b,c`` or ``start:stop:num`` (floats, linspace) or ``a:b`` (integers, inclusive)."""
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)\s*(?::\s*(\d+)\s*)?", text)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not (math.isfinite(a) and math.isfinite(b)):
            raise InputError(f"{text!r}: a range needs finite ends")
        if integer and m.group(3) is None:
            if a != int(a) or b != int(b) or b < a:
                raise InputError(f"{text!r}: an integer range a:b needs integers a <= b")
            if b - a + 1 > _MAX_LIST:
                raise InputError(f"{text!r}: at most {_MAX_LIST} values")
            return list(range(int(a), int(b) + 1))
        if m.group(3) is None or int(m.group(3)) < 1:
            raise InputError(f"{text!r}: a float range is start:stop:count")
        if int(m.group(3)) > _MAX_LIST:
            raise InputError(f"{text!r}: at most {_MAX_LIST} values")
        return [float(v) for v in np.linspace(a, b, int(m.group(3)))]
    return _floats(text)


def coerce(key: str, default: Any, value: Any) -> Any:
    """Convert an override ``value`` (typed, or the text of ``--set key=value``) to the type of
    ``default``: bool, int, float, 3-vector (tuple), list of numbers, or list of 3-vectors.
    Raises InputError on a malformed or out-of-range value."""
    text = value if isinstance(value, str) else None
    try:
        if isinstance(default, bool):
            if text is None:
                out = bool(value)
            elif text.strip().lower() in ("1", "true", "yes", "on"):
                out = True
            elif text.strip().lower() in ("0", "false", "no", "off"):
                out = False
            else:
                raise InputError(f"{key}: {text!r} is not a boolean (true/false)")
        elif isinstance(default, int):
            f = float(text) if text is not None else value
            if not math.isfinite(f) or f != int(f):
                raise InputError(f"{key} must be an integer, got {value!r}")
            out = int(f)
        elif isinstance(default, float):
            out = float(text) if text is not None else float(value)
        elif isinstance(default, tuple):
            out = tuple(_floats(text)) if text is not None else tuple(float(v) for v in value)
            if len(out) != len(default):
                raise InputError(f"{key} needs {len(default)} numbers, got {len(out)}")
        elif isinstance(default, list) and default and isinstance(default[0], tuple):
            if text is not None:
                out = [tuple(_floats(part)) for part in text.split(";") if part.strip()]
            else:
                out = [tuple(float(v) for v in vec) for vec in value]
            if not out or any(len(v) != 3 for v in out):
                raise InputError(f"{key} needs 3-vectors separated by ';' (e.g. 1,0,0;0,1,0)")
        elif isinstance(default, list):
            integer = isinstance(default[0], int)
            out = _parse_list(text, integer) if text is not None else list(value)
            if integer:
                if any(not math.isfinite(float(v)) or float(v) != int(v) for v in out):
                    raise InputError(f"{key} must be integers, got {value!r}")
                out = [int(v) for v in out]
            else:
                out = [float(v) for v in out]
            if not out:
                raise InputError(f"{key} needs at least one value")
            if len(out) > _MAX_LIST:
                raise InputError(f"{key}: at most {_MAX_LIST} values")
        else:   # pragma: no cover - every default is one of the above
            raise InputError(f"{key} cannot be overridden")
    except (TypeError, ValueError, OverflowError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"{key}: cannot read {value!r} as {type(default).__name__}") from None
    _check_range(key, out)
    return out


def _check_range(key: str, value: Any) -> None:
    flat = []
    for v in (value if isinstance(value, (list, tuple)) else [value]):
        flat.extend(v if isinstance(v, tuple) else [v])
    if any(isinstance(v, float) and not math.isfinite(v) for v in flat):
        raise InputError(f"{key} must be finite, got {value!r}")
    if any(isinstance(v, float) and abs(v) > _MAX_MAGNITUDE for v in flat):
        raise InputError(f"{key} must be at most {_MAX_MAGNITUDE:g} in magnitude, got {value!r}")
    if key in _POSITIVE and any(v <= 0 for v in flat):
        raise InputError(f"{key} must be positive, got {value!r}")
    if key in _POSITIVE and any(v < _MIN_POSITIVE for v in flat):
        raise InputError(f"{key} must be at least {_MIN_POSITIVE:g}, got {value!r}")
    if key in _INT_MIN and any(v < _INT_MIN[key] for v in flat):
        raise InputError(f"{key} must be at least {_INT_MIN[key]}, got {value!r}")
    if key in _MAX and any(v > _MAX[key] for v in flat):
        raise InputError(f"{key} must be at most {_MAX[key]}, got {value!r}")
    if isinstance(value, tuple) and key in ("axis", "direction") and not any(flat):
        raise InputError(f"{key} must not be the zero vector")
    if key in ("T", "translations") and any(math.hypot(*v) < _MIN_POSITIVE
                                            for v in (value if key == "translations" else [value])):
        raise InputError(f"{key}: a zero translation has no epipolar geometry (T-hat is undefined); "
                         f"give a translation of length at least {_MIN_POSITIVE:g}")
    if key.endswith("_ratios") and not any(flat):
        raise InputError(f"{key}: the translation-ratio error is relative to (dx/dz, dy/dz), which "
                         f"must not be (0, 0)")


def resolve_params(experiment: Any, overrides: dict | None = None) -> dict:
    """The experiment's defaults with ``overrides`` ({key: value or text}) applied.

    Raises InputError for a key the experiment does not have (naming the valid ones).
    """
    params = dict(experiment.defaults)
    for key, value in (overrides or {}).items():
        if key not in params:
            raise InputError(f"{experiment.name} has no parameter {key!r}; "
                             f"its parameters are: {', '.join(sorted(params))}")
        params[key] = coerce(key, experiment.defaults[key], value)
    return params


def format_param(v: Any) -> str:
    """A parameter value as the verdict files print it: lists in [], vectors in ()."""
    if isinstance(v, list):
        return "[" + ", ".join(format_param(x) for x in v) + "]"
    if isinstance(v, tuple):
        return "(" + ", ".join(format_cell(x) for x in v) + ")"
    return format_cell(v)


def scene_kwargs(params: dict, **motion: Any) -> dict:
    """make_scene keyword arguments from the scene part of ``params`` plus the motion."""
    kw = {k: params[k] for k in SCENE_DEFAULTS if k in params}
    kw.update(motion)
    return kw

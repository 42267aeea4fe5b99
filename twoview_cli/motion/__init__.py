"""The papers' algorithms, pure numpy: nothing here knows about images, files or click."""

from .result import MotionResult
from .weng1989 import estimate_motion, ROTATION_METHODS
from .tsai_huang1984 import estimate_motion_tsai_huang
from .longuet_higgins import estimate_motion_lt

ALGORITHMS = {
    "weng": estimate_motion,
    "tsai-huang": estimate_motion_tsai_huang,
    "lt": estimate_motion_lt,
}

__all__ = ["MotionResult", "estimate_motion", "estimate_motion_tsai_huang",
           "estimate_motion_lt", "ALGORITHMS", "ROTATION_METHODS"]

"""Typed errors.  Each subclasses the library base and a builtin, so callers may catch either.

The CLI maps them to exit codes: ``InputError``/``CalibrationError`` -> 2 (usage / input),
``EstimationError`` -> 3 (estimation impossible).  A degenerate configuration is not an
error: the pair's report says so (``degenerate``) and ``twoview run`` exits 3 after writing it.
"""


class TwoviewError(Exception):
    """Base class of every error raised by twoview."""

    exit_code = 1


class InputError(TwoviewError, ValueError):
    """Invalid input: wrong shape, non-finite values, unreadable or mismatched images."""

    exit_code = 2


class ShapeError(InputError):
    """An array has the wrong shape; carries the expected and the actual shape."""

    def __init__(self, name, expected, actual):
        self.name, self.expected, self.actual = name, expected, tuple(actual)
        super().__init__(f"{name} must have shape {expected}, got {tuple(actual)}")


class ImageError(InputError, OSError):
    """An image is missing, unreadable or corrupt."""


class ImageSizeError(InputError):
    """The two images differ in size and one calibration was given for both; ``sizes`` says
    which is which (the message adds `twoview run`'s remedy; batch gives its own)."""

    def __init__(self, sizes: str):
        self.sizes = sizes
        super().__init__(f"{sizes}; give --calib2 for the second camera")


class CalibrationError(InputError):
    """A calibration file is missing, malformed or lacks a key."""


class OutputError(TwoviewError, OSError):
    """An output location cannot be written."""

    exit_code = 2


class EstimationError(TwoviewError, RuntimeError):
    """The motion cannot be estimated (too few correspondences, identical images)."""

    exit_code = 3

"""twoview: motion and structure from two perspective views, with error estimation.

Implements Weng, Huang & Ahuja (1989) with Tsai & Huang (1984) and the L-T composite as
baselines.  Convention everywhere: ``x2 = R @ x1 + T`` (camera-1 to camera-2 coordinates).
"""

__version__ = "0.1.0"

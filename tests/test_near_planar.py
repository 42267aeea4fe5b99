"""A planar wall seen from two positions 40 degrees apart (a photograph-like render: a bundled
fountain photograph texture-mapped onto the wall), through ``twoview run`` (CliRunner): not
called general and well conditioned, and the near_planar path when the ratio is in the band."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.calibration import read_calibration
from twoview_cli.cli.main import cli
from twoview_cli.metrics import rotation_error_deg, translation_error_deg

ROOT = Path(__file__).resolve().parents[1]
CALIB = ROOT / "calib" / "fountain-P11.yaml"
TEXTURE = ROOT / "samples" / "fountain-P11" / "0004.jpg"
WALL_D = 3.0


def camera_facing_wall(deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera on a circle of radius WALL_D about the wall's centre (0, 0, WALL_D), turned by
    deg about y, looking at that centre: (R (3, 3) world -> camera, C (3,) its centre)."""
    t = np.radians(deg)
    C = np.array([WALL_D * np.sin(t), 0.0, WALL_D * (1 - np.cos(t))])
    R = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    return R, C


def render_wall(texture, K, deg, rng, noise=3.0, quality=75):
    """The wall z = WALL_D carrying ``texture`` (as seen frontally from the origin through K)
    in the camera at ``deg``: image = texture warped by K R (I - C e3^T / d) K^-1, with
    Gaussian noise (grey levels) and JPEG.  -> (uint8 BGR image, R, C)."""
    R, C = camera_facing_wall(deg)
    H = K @ R @ (np.eye(3) - np.outer(C, [0, 0, 1]) / WALL_D) @ np.linalg.inv(K)
    im = cv2.warpPerspective(texture, H, (texture.shape[1], texture.shape[0]), flags=cv2.INTER_AREA)
    im = np.clip(im + rng.normal(0, noise, im.shape), 0, 255).astype(np.uint8)
    return cv2.imdecode(cv2.imencode(".jpg", im, [cv2.IMWRITE_JPEG_QUALITY, quality])[1], 1), R, C


@pytest.fixture(scope="module")
def wall(tmp_path_factory):
    """Views at -20 and +20 degrees (40 apart), and the true x2 = R x1 + T."""
    tmp = tmp_path_factory.mktemp("wall")
    tex = cv2.imread(str(TEXTURE))
    K = read_calibration(CALIB).scaled_to(tex.shape[1], tex.shape[0]).K
    rng = np.random.default_rng(7)
    im1, R1, C1 = render_wall(tex, K, -20.0, rng)
    im2, R2, C2 = render_wall(tex, K, 20.0, rng)
    cv2.imwrite(str(tmp / "1.png"), im1)
    cv2.imwrite(str(tmp / "2.png"), im2)
    R = R2 @ R1.T
    return tmp, R, R2 @ (C1 - C2)


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


class TestWallFortyDegrees:
    def test_is_planar_not_a_rotation_nor_general(self, wall):
        tmp, R, T = wall
        r = run(["run", tmp / "1.png", tmp / "2.png", "--calib", CALIB, "--out", tmp / "a",
                 "--json", "--no-crosscheck"])
        assert r.exit_code == 0, r.output
        rep = json.loads(r.stdout)
        c = rep["configuration"]
        # under a focal of a few px a plane seen from two sides is a "rotation": not considered
        assert c["configuration"] == "planar"
        m = rep["motion"]
        assert rotation_error_deg(np.array(m["R"]), R) < 0.1
        assert translation_error_deg(np.array(m["translation_direction"]), T) < 0.5

    def test_in_the_ratio_band_the_general_model_must_prove_itself(self, wall):
        """With --max-h-ratio 1 the ratio (<= 1) says "general"; the general model's own
        evidence (a plane does not determine E) sends it to near_planar, flagged."""
        tmp, R, T = wall
        r = run(["run", tmp / "1.png", tmp / "2.png", "--calib", CALIB, "--out", tmp / "b",
                 "--json", "--no-crosscheck", "--max-h-ratio", "1"])
        rep = json.loads(r.stdout)
        c = rep["configuration"]
        assert c["configuration"] == "near_planar" and c["homography_configuration"] == "planar"
        assert c["near_planar_reason"]
        assert r.exit_code == 3 and rep["estimated_errors"]["degenerate"] is True
        assert any(w.startswith("near planar") for w in rep["warnings"])
        assert rotation_error_deg(np.array(rep["motion"]["R"]), R) < 0.1     # the plane's motion
        assert "DEGENERATE" in run(["run", tmp / "1.png", tmp / "2.png", "--calib", CALIB,
                                    "--out", tmp / "c", "--no-crosscheck", "--max-h-ratio",
                                    "1"]).stdout

"""ChArUco calibration (issue 15, item 2): the board, detection on rendered views (several of
them showing part of the board), calibrate_charuco to known intrinsics for the pinhole and the
fisheye model, and ``twoview calib --charuco`` with its usage errors."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from calib_render import look_poses, render
from twoview_cli.calibration.files import read_calibration
from twoview_cli.calibration.charuco import MIN_CORNERS, calibrate_charuco, charuco_board, detect_charuco
from twoview_cli.cli.main import cli
from twoview_cli.errors import InputError

SIZE = (640, 480)
SQUARES, SQUARE, MARKER, DICT = (7, 5), 1.0, 0.7, "DICT_4X4_50"
PINHOLE = ("pinhole", np.array([[600.0, 0, 322], [0, 603, 236], [0, 0, 1]]),
           np.array([-0.12, 0.03, 0, 0, 0]))
FISHEYE = ("fisheye", np.array([[300.0, 0, 324], [0, 301, 236], [0, 0, 1]]),
           np.array([0.03, -0.01, 0.004, -0.001]))
TEXEL, MARGIN = 80, 40          # texels per square, white margin around the board


def board_views(tmp_path_factory, name, camera, distance, spread, seed, n=14):
    """n rendered views of the board (PNG paths) and their true poses."""
    import cv2
    model, K, D = camera
    rng = np.random.default_rng(seed)
    board = charuco_board(SQUARES, SQUARE, MARKER, DICT)
    tex = board.generateImage((SQUARES[0] * TEXEL + 2 * MARGIN, SQUARES[1] * TEXEL + 2 * MARGIN),
                              marginSize=MARGIN)
    d = tmp_path_factory.mktemp(name)
    paths, poses = [], look_poses(rng, n, distance, np.array([3.5, 2.5, 0]), spread=spread)
    for i, (rv, tv) in enumerate(poses):
        img = render(tex, TEXEL / SQUARE, (MARGIN - 0.5, MARGIN - 0.5), K, D, model, rv, tv, SIZE, rng)
        paths.append(d / f"view{i:02d}.png")
        cv2.imwrite(str(paths[-1]), img)
    return paths, poses


@pytest.fixture(scope="module")
def pinhole_views(tmp_path_factory):
    return board_views(tmp_path_factory, "charuco_pinhole", PINHOLE, 11.0, 0.5, 5)


@pytest.fixture(scope="module")
def fisheye_views(tmp_path_factory):
    return board_views(tmp_path_factory, "charuco_fisheye", FISHEYE, 6.0, 1.0, 6, n=10)


def check_intrinsics(cal, K, std):
    """0.5% on the focal lengths, 2 px on the principal point, and within 4 std."""
    assert np.abs(np.diag(cal.K)[:2] / np.diag(K)[:2] - 1).max() < 0.005
    assert np.abs(cal.K[:2, 2] - K[:2, 2]).max() < 2.0
    k = np.array([cal.K[0, 0], cal.K[1, 1], cal.K[0, 2], cal.K[1, 2]])
    true = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])
    assert np.all(np.abs(k - true) < 4 * np.array([std[n] for n in ("fx", "fy", "cx", "cy")]))


class TestDetectCharuco:
    def test_corners_are_where_the_camera_puts_them(self, pinhole_views):
        import cv2
        model, K, D = PINHOLE
        board = charuco_board(SQUARES, SQUARE, MARKER, DICT)
        paths, poses = pinhole_views
        partial = 0
        for p, (rv, tv) in zip(paths, poses):
            obj, img, ids = detect_charuco(board, cv2.imread(str(p), cv2.IMREAD_GRAYSCALE))
            if len(ids) == 0:
                continue
            proj = cv2.projectPoints(obj, rv, tv, K, D)[0].reshape(-1, 2)
            assert np.abs(proj - img).max() < 0.5          # corner detection on 2 grey-level noise
            partial += 0 < len(ids) < 24
        assert partial >= 3                                 # views with part of the board

    def test_dictionary_names(self):
        assert charuco_board((5, 5), 1, 0.5, "4x4_50").getDictionary().bytesList.shape[0] == 50

    @pytest.mark.parametrize("args, match", [
        (((7, 5), 1, 0.5, "DICT_9X9_1"), "unknown ArUco dictionary"),
        (((7, 5), 1, 1.0, DICT), "marker smaller than the square"),
        (((15, 15), 1, 0.5, DICT), "112 markers but DICT_4X4_50 holds only 50"),
        (((1, 5), 1, 0.5, DICT), "2 to 1000 squares per side"),
    ])
    def test_bad_boards(self, args, match):
        with pytest.raises(InputError, match=match):
            charuco_board(*args)


class TestCalibrateCharuco:
    def test_pinhole_known_intrinsics(self, pinhole_views):
        paths, _ = pinhole_views
        r = calibrate_charuco(paths, SQUARES, SQUARE, MARKER, DICT)
        assert r.rms_px < 0.3 and r.calibration.model == "pinhole"
        check_intrinsics(r.calibration, PINHOLE[1], r.std_intrinsics)
        assert r.calibration.std.size == 9
        counts = r.calibration.extra["corners_per_view"]
        assert min(counts) >= MIN_CORNERS and sum(c < 24 for c in counts) >= 3
        assert len(r.per_view_errors) + len(r.skipped) == len(paths)

    def test_fisheye_known_intrinsics(self, fisheye_views):
        paths, _ = fisheye_views
        r = calibrate_charuco(paths, SQUARES, SQUARE, MARKER, DICT, model="fisheye")
        assert r.rms_px < 0.3 and r.calibration.model == "fisheye"
        check_intrinsics(r.calibration, FISHEYE[1], r.std_intrinsics)

    def test_too_few_views(self, pinhole_views):
        paths, _ = pinhole_views
        with pytest.raises(InputError, match="at least 3 are needed"):
            calibrate_charuco(paths[:3], (5, 7), SQUARE, MARKER, "DICT_5X5_50")


def calib(*args):
    return CliRunner().invoke(cli, ["calib", *map(str, args)], catch_exceptions=False)


class TestCalibCharucoCommand:
    def test_writes_a_pinhole_file(self, pinhole_views, tmp_path):
        out = tmp_path / "c.json"
        r = calib(*pinhole_views[0], "--charuco", "7x5", "--square", "1", "--marker", "0.7",
                  "--dictionary", "DICT_4X4_50", "-o", out, "--debug-dir", tmp_path / "dbg")
        assert r.exit_code == 0, r.output
        cal = read_calibration(out)
        assert cal.model == "pinhole" and cal.std is not None
        assert np.abs(np.diag(cal.K)[:2] / np.diag(PINHOLE[1])[:2] - 1).max() < 0.005
        d = json.loads(out.read_text())
        assert d["camera_model"] == "pinhole" and d["charuco_dictionary"] == "DICT_4X4_50"
        assert len(list((tmp_path / "dbg").glob("*_corners.png"))) == d["nr_of_frames"]

    def test_fisheye_model(self, fisheye_views, tmp_path):
        out = tmp_path / "f.yaml"
        r = calib(*fisheye_views[0], "--charuco", "7x5", "--marker", "0.7", "--model", "fisheye",
                  "-o", out)
        assert r.exit_code == 0, r.output
        assert "camera model        fisheye" in r.output
        assert read_calibration(out).model == "fisheye"

    @pytest.mark.parametrize("extra, match", [
        (["--marker", "0.5"], "give --charuco too"),
        (["--dictionary", "DICT_4X4_50"], "give --charuco too"),
        (["--charuco", "7x5", "--board", "6x9"], "give one of them"),
        (["--charuco", "7x5", "--marker", "2"], "must be smaller than the square"),
        (["--charuco", "7x5", "--dictionary", "nope"], "unknown ArUco dictionary"),
        (["--model", "omni"], "'omni' is not one of"),
    ])
    def test_usage_errors(self, pinhole_views, tmp_path, extra, match):
        r = calib(*pinhole_views[0][:3], *extra, "-o", tmp_path / "x.yaml")
        assert r.exit_code == 2 and match in r.output, r.output
        assert not (tmp_path / "x.yaml").exists()

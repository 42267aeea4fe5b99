"""Calibration (validation, undistortion), calibration files (read/write round trips, atomic
writes), load_image, and the CLI's handling of bad options, interrupts and internal errors."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.calibration import Calibration, load_image, read_calibration, write_calibration
from twoview_cli.cli.main import cli
from twoview_cli.errors import CalibrationError, ImageError, OutputError, ShapeError
from twoview_cli.fileio import atomic_path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
CHESS_CALIB = ROOT / "calib" / "chessboard.yaml"
CHESS = sorted((ROOT / "calib" / "chessboard").glob("*.jpg"))
K = np.array([[700.0, 0, 320], [0, 705, 250], [0, 0, 1]])


def reproject(cal, x_n):
    import cv2
    obj = np.column_stack([x_n, np.ones(len(x_n))])
    return cv2.projectPoints(obj, np.zeros(3), np.zeros(3), cal.K, cal.dist)[0].reshape(-1, 2)


def corners_and_grid(w, h, n=7):
    u, v = np.meshgrid(np.linspace(-0.5, w - 0.5, n), np.linspace(-0.5, h - 0.5, n))
    return np.column_stack([u.ravel(), v.ravel()])


class TestCalibration:
    def test_strong_distortion_is_inverted_to_convergence(self):
        # OpenCV's default 5 iterations leave ~0.1 px at the corners for this lens
        cal = Calibration(K=K, dist=np.array([-0.3, 0.1, 0, 0, 0]), width=640, height=512)
        x = corners_and_grid(640, 512)
        assert np.abs(reproject(cal, cal.undistort(x)) - x).max() < 1e-6

    def test_undistort_refuses_points_it_cannot_invert(self):
        # r_d = r (1 - 0.3 r^2) peaks at r_d = 0.70: radii beyond have no undistorted point
        cal = Calibration(K=K, dist=np.array([-0.3, 0, 0, 0, 0]), width=640, height=512,
                          source="cam.yaml")
        far = np.array([[320.0, 250.0], [3000.0, 2500.0]])
        with pytest.raises(CalibrationError, match=r"cam.yaml: .*1 of 2 points.*k1=-0.3, k2=0"):
            cal.undistort(far)

    def test_zero_distortion_is_K_inverse(self):
        cal = read_calibration(CALIB)
        x = corners_and_grid(cal.width, cal.height)
        xn = cal.undistort(x)
        expect = (x - cal.K[:2, 2]) / np.diag(cal.K)[:2]
        assert np.allclose(xn, expect, rtol=0, atol=1e-12)

    def test_undistort_shape(self):
        with pytest.raises(ShapeError):
            read_calibration(CALIB).undistort(np.zeros((4, 3)))

    @pytest.mark.parametrize("dist, message", [([50.0, 0, 0, 0, 0], "k1=50"),
                                               ([-1.0, 0, 0, 0, 0], "k1=-1"),
                                               ([0, 0, 0.5, 0.5, 0], "p1=0.5")])
    def test_implausible_distortion_is_refused_on_construction(self, dist, message):
        with pytest.raises(CalibrationError, match=message):
            Calibration(K=K, dist=np.array(dist), width=640, height=512)

    def test_scaled_keeps_source_and_warnings(self):
        cal = Calibration(K=K, dist=np.zeros(5), width=640, height=512, source="c", warnings=("w",))
        half = cal.scaled_to(320, 256)
        assert half.source == "c" and half.warnings == ("w",)
        assert np.isclose(half.K[0, 0], 350.0)


class TestCalibrationFiles:
    @pytest.fixture
    def cal(self):
        c = read_calibration(CHESS_CALIB)
        return Calibration(K=c.K, dist=c.dist, width=c.width, height=c.height,
                           extra={"avg_reprojection_error": 0.15, "per_view_reprojection_errors": [0.1, 0.2],
                                  "board_width": 6, "square_size": 25.0})

    @pytest.mark.parametrize("suffix", [".yaml", ".yml", ".xml", ".json"])
    def test_round_trip(self, cal, tmp_path, suffix):
        p = tmp_path / f"cam{suffix}"
        write_calibration(p, cal)
        back = read_calibration(p)
        assert np.array_equal(back.K, cal.K) and np.array_equal(back.dist, cal.dist)
        assert (back.width, back.height) == (cal.width, cal.height)
        assert [q.name for q in tmp_path.iterdir()] == [p.name]            # no temporary left
        if suffix == ".json":
            assert json.loads(p.read_text())["per_view_reprojection_errors"] == [0.1, 0.2]

    def test_missing_distortion_warns(self, tmp_path):
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"image_width": 640, "image_height": 512, "camera_matrix": K.tolist()}))
        c = read_calibration(p)
        assert np.array_equal(c.dist, np.zeros(5)) and "assuming no lens distortion" in c.warnings[0]

    def test_filestorage_writing_nothing_is_an_output_error(self, cal, tmp_path, monkeypatch):
        import twoview_cli.calibration.files as io
        monkeypatch.setattr(io, "_write_filestorage", lambda tmp, calib: None)    # a full disk
        with pytest.raises(OutputError, match="c.yaml: .*empty"):
            write_calibration(tmp_path / "c.yaml", cal)
        assert list(tmp_path.iterdir()) == []

    def test_half_written_file_is_an_output_error(self, cal, tmp_path, monkeypatch):
        import twoview_cli.calibration.files as io
        real = io._write_filestorage

        def half(tmp, calib):
            real(tmp, calib)
            tmp.write_bytes(tmp.read_bytes()[:150])
        monkeypatch.setattr(io, "_write_filestorage", half)
        with pytest.raises(OutputError, match="does not read back"):
            write_calibration(tmp_path / "c.yaml", cal)
        assert list(tmp_path.iterdir()) == []

    def test_unwritable_location(self, cal, tmp_path):
        (tmp_path / "file").write_text("x")
        with pytest.raises(OutputError):
            write_calibration(tmp_path / "file" / "c.json", cal)


class TestAtomicPath:
    def test_os_error_in_body_is_an_output_error(self, tmp_path):
        with pytest.raises(OutputError, match="x.bin"):
            with atomic_path(tmp_path / "x.bin"):
                raise OSError(28, "No space left on device")
        assert list(tmp_path.iterdir()) == []

    def test_empty_file_is_not_committed(self, tmp_path):
        with pytest.raises(OutputError, match="nothing was written"):
            with atomic_path(tmp_path / "x.bin"):
                pass
        assert list(tmp_path.iterdir()) == []


class TestLoadImage:
    def test_jpeg_identical_to_opencv(self):
        import cv2
        grey, rgb = load_image(SAMPLES / "0004.jpg")
        bgr = cv2.imread(str(SAMPLES / "0004.jpg"))
        assert np.array_equal(rgb[:, :, ::-1], bgr)
        assert np.array_equal(grey, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))

    def test_16_bit_scaled(self, tmp_path):
        import cv2
        rng = np.random.default_rng(3)
        k = rng.integers(0, 256, (80, 96)).astype(np.uint16)
        cv2.imwrite(str(tmp_path / "g.png"), k * 257)
        grey, rgb = load_image(tmp_path / "g.png")
        assert np.array_equal(grey, k) and np.array_equal(rgb[:, :, 1], k)

    def test_rgba_drops_alpha(self, tmp_path):
        from PIL import Image
        rng = np.random.default_rng(4)
        a = rng.integers(0, 256, (70, 90, 4)).astype(np.uint8)
        Image.fromarray(a, "RGBA").save(tmp_path / "a.png")
        assert np.array_equal(load_image(tmp_path / "a.png")[1], a[:, :, :3])

    def test_pixel_limit_on_the_header(self, tmp_path):
        import cv2
        cv2.imwrite(str(tmp_path / "a.png"), np.zeros((100, 200), np.uint8))
        with pytest.raises(ImageError, match="200x100"):
            load_image(tmp_path / "a.png", max_pixels=19_999)
        assert load_image(tmp_path / "a.png", max_pixels=20_000)[0].shape == (100, 200)

    def test_too_small(self, tmp_path):
        import cv2
        cv2.imwrite(str(tmp_path / "a.png"), np.zeros((63, 500), np.uint8))
        with pytest.raises(ImageError, match="at least 64 px"):
            load_image(tmp_path / "a.png")


def invoke(args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert "Traceback" not in r.output
    return r


def one_error_line(r):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("twoview: error: "), r.stderr
    return lines[0]


PAIR = [SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB]


class TestOptions:
    @pytest.mark.parametrize("opt", [["--alpha", "nan"], ["--sigma", "1e300"], ["--sigma", "nan"],
                                     ["--seed", str(2 ** 40)], ["--seed", "-1"],
                                     ["--grid", "100000x100000"], ["--grid", "3000x3000"],
                                     ["--grid", "0x4"], ["--fb-threshold", "nan"],
                                     ["--ransac-threshold", "-1"], ["--ransac-threshold", "inf"],
                                     ["--max-side", "10"], ["--max-pixels", "0"], ["--gird", "3x3"]],
                             ids=lambda o: " ".join(o))
    def test_run_option_is_a_usage_error(self, opt, tmp_path):
        r = invoke(["run", *PAIR, "--out", tmp_path / "o", *opt])
        assert r.exit_code == 2
        assert opt[0] in one_error_line(r) and "--help" in r.stderr
        assert not (tmp_path / "o").exists()

    @pytest.mark.parametrize("opt", [["--board", "1x1"], ["--board", "2x9"], ["--board", "5000x5000"],
                                     ["--square", "1e400"], ["--square", "nan"], ["-o", "c.txt"]],
                             ids=lambda o: " ".join(o))
    def test_calib_option_is_a_usage_error(self, opt, tmp_path):
        r = invoke(["calib", *CHESS[:3], "-o", tmp_path / "c.yaml", *opt])
        assert r.exit_code == 2 and opt[0] in one_error_line(r)
        assert not (tmp_path / "c.yaml").exists()


class TestCalibCommand:
    @pytest.mark.parametrize("suffix", [".json", ".xml"])
    def test_writes_what_run_reads(self, tmp_path, suffix):
        out = tmp_path / f"cam{suffix}"
        r = invoke(["calib", *CHESS[:8], "--board", "6x9", "-o", out])
        assert r.exit_code == 0, r.output
        c = read_calibration(out)
        assert c.width == 640 and abs(c.K[0, 0] - read_calibration(CHESS_CALIB).K[0, 0]) < 20
        assert c.model == "pinhole" and c.dist.size == 5 and "camera model        pinhole" in r.output
        assert "pinhole" in out.read_text()                       # camera_model recorded

    def test_fisheye_model_on_the_chessboards(self, tmp_path):
        """--model fisheye on the real, mildly distorted set: the fisheye model fits it as well as
        the pinhole one (RMS 0.15 px both; the pinhole's p2 = 0.0024 moves its cx by 4 px), with
        the same focal length to 1%."""
        out = tmp_path / "fish.yaml"
        r = invoke(["calib", *CHESS, "--board", "6x9", "--model", "fisheye", "-o", out])
        assert r.exit_code == 0, r.output
        f, p = read_calibration(out), read_calibration(CHESS_CALIB)
        assert f.model == "fisheye" and f.dist.size == 4 and f.std.size == 8
        assert float(r.output.split("RMS reprojection")[1].split("px")[0]) < 0.2
        assert np.abs(np.diag(f.K)[:2] / np.diag(p.K)[:2] - 1).max() < 0.01

    @pytest.mark.parametrize("where", ["--debug", "-o"])
    def test_output_under_a_file(self, tmp_path, where):
        (tmp_path / "f").write_text("x")
        args = ["calib", *CHESS[:3], "-o", tmp_path / "c.yaml"]
        args += [where, tmp_path / "f" / ("sub" if where == "--debug" else "c.yaml")]
        r = invoke(args)
        assert r.exit_code == 2 and "is a file" in one_error_line(r)
        assert (tmp_path / "f").read_text() == "x" and not (tmp_path / "c.yaml").exists()


class TestGroup:
    def test_ctrl_c_exits_130(self, tmp_path, monkeypatch):
        import twoview_cli.pipeline as pipeline

        def interrupted(*a, **k):
            raise KeyboardInterrupt
        monkeypatch.setattr(pipeline, "run_pair", interrupted)
        r = invoke(["run", *PAIR, "--out", tmp_path / "o"])
        assert r.exit_code == 130 and "interrupted" in r.stderr

    def test_internal_error_is_one_line_exit_1(self, tmp_path, monkeypatch):
        import twoview_cli.pipeline as pipeline

        def bug(*a, **k):
            raise ZeroDivisionError("a bug")
        monkeypatch.setattr(pipeline, "run_pair", bug)
        r = invoke(["run", *PAIR, "--out", tmp_path / "o"])
        assert r.exit_code == 1 and "ZeroDivisionError: a bug" in one_error_line(r)

    def test_missing_distortion_warned_once(self, tmp_path):
        c = read_calibration(CALIB)
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"image_width": c.width, "image_height": c.height,
                                 "camera_matrix": c.K.tolist()}))
        r = invoke(["run", *PAIR[:2], "--calib", p, "--calib2", p, "--out", tmp_path / "o",
                    "--no-crosscheck", "--grid", "13x13", "--max-side", "512"])
        assert r.exit_code == 0, r.output
        assert r.stderr.count("assuming no lens distortion") == 1

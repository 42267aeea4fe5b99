"""End to end on the bundled real pairs, ``twoview calib``, and every bad input of ``twoview run``."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.calibration import read_calibration
from twoview_cli.cli.main import cli
from twoview_cli.ground_truth import load_ground_truth, relative_motion
from twoview_cli.metrics import rotation_error_deg, translation_error_deg

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
CHESS = sorted((ROOT / "calib" / "chessboard").glob("*.jpg"))


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture
def pair45(bundled_run):
    """(result, out) of the default run --json on 0004-0005 (conftest.bundled_run)."""
    return bundled_run


def check_schema(rep):
    assert rep["schema"] == "twoview.report/1"
    for key in ("images", "calibration", "options", "versions", "correspondences", "motion",
                "estimated_errors", "image_error", "crosscheck", "timing_s", "outputs"):
        assert key in rep, key
    c = rep["correspondences"]
    assert c["used"] + c["trimmed"] <= c["sampled"] and set(c["rejected"]) == {
        "out_of_image", "forward_backward", "silhouette", "robust_outlier"}
    m = rep["motion"]
    R = np.array(m["R"])
    assert R.shape == (3, 3) and np.allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.isclose(np.linalg.norm(m["translation_direction"]), 1.0)
    assert isinstance(m["translation_vanishes"], bool)
    e = rep["estimated_errors"]
    for k in ("sigma_px", "E_rel", "T_rel", "R_rel", "rotation_angle_std_deg", "translation_direction_std_deg"):
        assert e[k] > 0, k
    assert np.array(e["rotation_vector_covariance"]).shape == (3, 3)
    assert isinstance(e["degenerate"], bool)
    assert rep["image_error"]["pixels"] > 0
    assert rep["versions"]["twoview"] and rep["versions"]["opencv"]


class TestRunEndToEnd:
    def test_accuracy_against_ground_truth(self, pair45):
        r, out = pair45
        assert r.exit_code == 0, r.output
        rep = json.loads(r.output)
        check_schema(rep)
        R, T = relative_motion(load_ground_truth(SAMPLES / "cameras.json"), "0004.jpg", "0005.jpg")
        assert rotation_error_deg(np.array(rep["motion"]["R"]), R) < 0.1
        assert translation_error_deg(np.array(rep["motion"]["translation_direction"]), T) < 0.5
        assert not rep["estimated_errors"]["degenerate"]

    def test_thresholds_are_pixels_of_the_flow(self, pair45, tmp_path):
        """The bundled pair upsampled 2x (3072 x 2048, JPEG 95; the flow still at 1536 px): its
        pixel thresholds are 2 full-size pixels, so the forward-backward check rejects about as
        many samples as on the pair itself (measured 330 against 341 of 1200; the copies differ
        by resampling and JPEG).  Thresholds of 1 full-size pixel, 0.5 px of the flow, rejected
        421 there: the test allows 3 % of the samples (36)."""
        import cv2
        for name in ("0004.jpg", "0005.jpg"):
            im = cv2.imread(str(SAMPLES / name))
            cv2.imwrite(str(tmp_path / name), cv2.resize(im, (3072, 2048), interpolation=cv2.INTER_CUBIC),
                        [cv2.IMWRITE_JPEG_QUALITY, 95])
        r = run(["run", tmp_path / "0004.jpg", tmp_path / "0005.jpg", "--calib", CALIB, "--out",
                 tmp_path / "out", "--json", "--no-crosscheck"])
        assert r.exit_code == 0, r.output
        big, native = json.loads(r.output), json.loads(pair45[0].output)
        assert big["options_used"]["thresholds_px"] == {"forward_backward": 2.0, "ransac": 2.0,
                                                        "alpha": 2.0, "min_parallax": 2.0}
        assert native["options_used"]["thresholds_px"]["forward_backward"] == 1.0
        fb = [rep["correspondences"]["rejected"]["forward_backward"] for rep in (big, native)]
        assert abs(fb[0] - fb[1]) <= 0.03 * native["correspondences"]["sampled"], fb

    def test_two_cameras_of_different_sizes(self, tmp_path):
        """--calib2 for a second camera whose image has another size: image 2 is resampled
        for the flow and its points mapped back to its own pixels and calibration."""
        import cv2
        small = tmp_path / "0005_small.png"
        cv2.imwrite(str(small), cv2.resize(cv2.imread(str(SAMPLES / "0005.jpg")), (1152, 768),
                                           interpolation=cv2.INTER_AREA))
        r = run(["run", SAMPLES / "0004.jpg", small, "--calib", CALIB, "--calib2", CALIB,
                 "--out", tmp_path / "o", "--json", "--no-crosscheck"])
        assert r.exit_code == 0, r.output
        rep = json.loads(r.output)
        assert rep["calibration"][1]["image_width"] == 1152
        R, T = relative_motion(load_ground_truth(SAMPLES / "cameras.json"), "0004.jpg", "0005.jpg")
        assert rotation_error_deg(np.array(rep["motion"]["R"]), R) < 0.1
        assert translation_error_deg(np.array(rep["motion"]["translation_direction"]), T) < 0.5

    def test_cauchy_loss_option(self, tmp_path):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB, "--loss",
                 "cauchy", "--out", tmp_path / "o", "--json", "--no-crosscheck"])
        assert r.exit_code == 0, r.output
        rep = json.loads(r.output)
        assert rep["motion"]["algorithm"] == "weng+cauchy" and rep["options"]["loss"] == "cauchy"
        R, _ = relative_motion(load_ground_truth(SAMPLES / "cameras.json"), "0004.jpg", "0005.jpg")
        assert rotation_error_deg(np.array(rep["motion"]["R"]), R) < 0.1

    def test_crosscheck_agrees(self, pair45):
        rep = json.loads(pair45[0].output)
        x = rep["crosscheck"]
        assert x["tool"] == "pycolmap" and not x["disagrees"]
        assert x["rotation_diff_deg"] < x["rotation_limit_deg"]

    def test_files(self, pair45):
        import open3d as o3d
        r, out = pair45
        rep = json.loads(r.output)
        assert json.loads((out / "report.json").read_text())["motion"] == rep["motion"]
        assert (out / "flow.png").stat().st_size > 0
        head = (out / "points.ply").read_bytes()[:400].decode("latin-1")
        assert "binary_little_endian" in head and "uchar red" in head
        pc = o3d.io.read_point_cloud(str(out / "points.ply"))
        n = len(pc.points)
        assert 0.9 * rep["correspondences"]["used"] + 2 <= n <= rep["correspondences"]["used"] + 2
        cols = np.asarray(pc.colors)
        assert cols.shape == (n, 3) and cols[:-2].std() > 0.05          # real image colours
        assert np.allclose(np.asarray(pc.points)[-2], 0)                  # camera 1 centre
        assert np.isclose(np.linalg.norm(np.asarray(pc.points)[-1]), 1)   # baseline = 1

    def test_refined_keeps_linear_solution(self, pair45):
        m = json.loads(pair45[0].output)["motion"]
        assert m["algorithm"] == "weng+sampson"
        lin = m["linear"]
        assert lin["rotation_std_deg"] > 0 and lin["translation_direction_std_deg"] > 0
        # the refinement moves the estimate by less than the linear solution's 3 std
        assert lin["rotation_diff_to_refined_deg"] < 3 * lin["rotation_std_deg"]
        assert lin["translation_diff_to_refined_deg"] < 3 * lin["translation_direction_std_deg"]

    def test_no_refine_is_the_paper_algorithm(self, pair45, tmp_path):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB, "--out",
                 tmp_path, "--no-crosscheck", "--no-refine", "--json"])
        m = json.loads(r.output)["motion"]
        assert m["algorithm"] == "weng" and m["linear"] is None
        # the default's linear solution is the paper's algorithm on its samples trimmed after
        # the refinement (trim.py); --no-refine trims on the linear solution's residuals.  An
        # estimate on n - k of n samples differs from the whole's by ~std sqrt(k / (n - k))
        full = json.loads(pair45[0].output)
        lin, c = full["motion"]["linear"], full["correspondences"]
        k = abs(c["trimmed"] - json.loads(r.output)["correspondences"]["trimmed"])
        bound = 3 * lin["rotation_std_deg"] * np.sqrt(max(k, 1) / c["used"])
        assert rotation_error_deg(np.array(m["R"]), np.array(lin["R"])) < bound

    def test_text_report(self, tmp_path):
        r = run(["run", SAMPLES / "0005.jpg", SAMPLES / "0006.jpg", "--calib", CALIB, "--out",
                 tmp_path, "--no-crosscheck", "--grid", "13x13"])
        assert r.exit_code == 0, r.output
        for s in ("translation", "rotation axis", "rotation angle", "image error", "estimated error R"):
            assert s in r.output


def bad_image(tmp_path):
    p = tmp_path / "corrupt.jpg"
    p.write_bytes(b"\xff\xd8\xff not a jpeg")
    return p


class TestRunBadInput:
    def expect(self, args, code, message, out):
        r = CliRunner().invoke(cli, [str(a) for a in args] + ["--out", str(out)])
        assert r.exit_code == code, r.output
        assert message in r.output and "Traceback" not in r.output
        assert not out.exists() or not any(out.iterdir())
        return r

    def test_missing_image(self, tmp_path):
        self.expect(["run", tmp_path / "nope.jpg", SAMPLES / "0005.jpg", "--calib", CALIB], 2,
                    "does not exist", tmp_path / "o")

    def test_corrupt_image(self, tmp_path):
        self.expect(["run", bad_image(tmp_path), SAMPLES / "0005.jpg", "--calib", CALIB], 2,
                    "cannot be decoded", tmp_path / "o")

    def test_different_sizes_one_calibration(self, tmp_path):
        import cv2
        small = tmp_path / "small.png"
        cv2.imwrite(str(small), cv2.imread(str(SAMPLES / "0005.jpg"))[:500, :700])
        self.expect(["run", SAMPLES / "0004.jpg", small, "--calib", CALIB], 2, "--calib2", tmp_path / "o")

    def test_non_uniform_size_mismatch(self, tmp_path):
        import cv2
        crop = [tmp_path / "a.png", tmp_path / "b.png"]
        for c, s in zip(crop, ("0004.jpg", "0005.jpg")):
            cv2.imwrite(str(c), cv2.imread(str(SAMPLES / s))[:900])
        self.expect(["run", *crop, "--calib", CALIB], 2, "not by a uniform resize", tmp_path / "o")

    def test_malformed_calibration(self, tmp_path):
        bad = tmp_path / "bad.yaml"
        bad.write_text("%YAML:1.0\n---\nimage_width: 1536\nimage_height: 1024\n")
        self.expect(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", bad], 2,
                    "missing key 'camera_matrix'", tmp_path / "o")

    def test_identical_images(self, tmp_path):
        self.expect(["run", SAMPLES / "0004.jpg", SAMPLES / "0004.jpg", "--calib", CALIB], 3,
                    "identical", tmp_path / "o")

    def test_too_few_correspondences(self, tmp_path):
        self.expect(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                     "--grid", "2x3"], 3, "need 8", tmp_path / "o")

    def test_output_not_writable(self, tmp_path):
        blocker = tmp_path / "file"
        blocker.write_text("x")
        r = CliRunner().invoke(cli, ["run", str(SAMPLES / "0004.jpg"), str(SAMPLES / "0005.jpg"),
                                     "--calib", str(CALIB), "--no-crosscheck", "--out", str(blocker / "sub")])
        assert r.exit_code == 2 and "output directory" in r.output
        assert blocker.read_text() == "x"

    def test_bad_option(self, tmp_path):
        self.expect(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                     "--grid", "banana"], 2, "COLSxROWS", tmp_path / "o")


class TestCalibrationFiles:
    def test_old_capitalised_keys(self, tmp_path):
        p = tmp_path / "old.yml"
        p.write_text("%YAML:1.0\n---\nimage_Width: 640\nimage_Height: 480\nCamera_Matrix: !!opencv-matrix\n"
                     "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 501., 240., 0., 0., 1. ]\n"
                     "Distortion_Coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
                     "   data: [ 0.1, -0.2, 0., 0., 0. ]\n")
        c = read_calibration(p)
        assert c.K[1, 1] == 501.0 and c.width == 640 and c.dist[1] == -0.2

    def test_json(self, tmp_path):
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"image_width": 640, "image_height": 480, "camera_matrix":
                                 [[500, 0, 320], [0, 500, 240], [0, 0, 1]], "distortion_coefficients": [0, 0, 0, 0, 0]}))
        assert read_calibration(p).K[0, 2] == 320

    def test_json_missing_key(self, tmp_path):
        from twoview_cli.errors import CalibrationError
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"image_width": 640, "image_height": 480, "distortion_coefficients": [0] * 5}))
        with pytest.raises(CalibrationError, match="camera_matrix"):
            read_calibration(p)

    def test_uniform_resize_scales_K(self):
        c = read_calibration(CALIB)
        h = c.scaled_to(768, 512)
        assert np.isclose(h.K[0, 0], c.K[0, 0] / 2) and np.isclose(h.K[0, 2], (c.K[0, 2] + 0.5) / 2 - 0.5)


class TestCalib:
    def test_chessboard(self, tmp_path):
        import cv2
        out = tmp_path / "cam.yaml"
        r = run(["calib", *CHESS, "--board", "6x9", "--square", "25mm", "-o", out])
        assert r.exit_code == 0, r.output
        assert "RMS reprojection" in r.output and "+-" in r.output
        c = read_calibration(out)
        rms = float(r.output.split("RMS reprojection")[1].split("px")[0])
        assert rms < 0.3
        obj = np.zeros((54, 3), np.float32)
        obj[:, :2] = np.mgrid[0:6, 0:9].T.reshape(-1, 2) * 25
        objs, imgs = [], []
        for p in CHESS:
            g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            ok, corners = cv2.findChessboardCorners(g, (6, 9))
            if ok:
                corners = cv2.cornerSubPix(g, corners, (11, 11), (-1, -1),
                                           (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3))
                objs.append(obj)
                imgs.append(corners)
        _, K, *_ = cv2.calibrateCamera(objs, imgs, g.shape[::-1], None, None)
        assert abs(c.K[0, 0] / K[0, 0] - 1) < 0.01
        fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
        assert np.allclose(fs.getNode("camera_matrix").mat(), c.K)
        for key in ("avg_reprojection_error", "per_view_reprojection_errors", "board_width", "square_size"):
            assert not fs.getNode(key).empty(), key

    def test_board_not_found(self, tmp_path):
        r = CliRunner().invoke(cli, ["calib", *map(str, CHESS[:4]), "--board", "5x5", "-o", str(tmp_path / "c.yaml")])
        assert r.exit_code == 2 and "at least 3" in r.output
        assert "found in 0 image(s) of the first 2" in r.output      # the last two cannot make three
        assert not (tmp_path / "c.yaml").exists()


class TestMain:
    def test_version_and_help(self):
        assert "twoview" in run(["--version"]).output
        assert "run" in run(["--help"]).output

"""The fisheye model (issue 15, item 3): Calibration(model="fisheye") undistortion and validation,
its files, cv2.fisheye calibration with intrinsics std (Jacobian checked by finite differences,
std by Monte Carlo), ``twoview calib --model fisheye`` on rendered fisheye chessboards, and
``twoview run`` taking a fisheye file unchanged."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from calib_render import chessboard_texture, inside_poses, look_poses, render
from twoview_cli.calibration import fisheye
from twoview_cli.calibration.uncertainty import intrinsics, undistort_jacobian, with_intrinsics
from twoview_cli.calibration import Calibration, read_calibration, write_calibration
from twoview_cli.calibration.chessboard import calibrate_views
from twoview_cli.cli.main import cli
from twoview_cli.errors import CalibrationError
from twoview_cli.metrics import rotation_error_deg, translation_error_deg

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
SIZE = (640, 480)
K = np.array([[300.0, 0, 324], [0, 301, 236], [0, 0, 1]])     # corners ~76 deg off the axis
D = np.array([0.03, -0.01, 0.004, -0.001])
TAN_SERIES = np.array([1 / 3, 2 / 15, 17 / 315, 62 / 2835])    # theta_d = tan(theta), to theta^9


def fish(K=K, D=D, **kw):
    return Calibration(K=K, dist=D, width=SIZE[0], height=SIZE[1], model="fisheye", **kw)


def project(X, K=K, D=D):
    """The fisheye model written out in numpy (fisheye.py's docstring): X (N, 3) -> px (N, 2)."""
    r = np.hypot(X[:, 0], X[:, 1]) / X[:, 2]
    th = np.arctan(r)
    thd = th * (1 + D[0] * th ** 2 + D[1] * th ** 4 + D[2] * th ** 6 + D[3] * th ** 8)
    s = np.where(r > 0, thd / np.where(r > 0, r, 1), 1.0)
    a, b = s * X[:, 0] / X[:, 2], s * X[:, 1] / X[:, 2]
    return np.column_stack([K[0, 0] * a + K[0, 2], K[1, 1] * b + K[1, 2]])


def grid(w=SIZE[0], h=SIZE[1], n=9):
    u, v = np.meshgrid(np.linspace(-0.5, w - 0.5, n), np.linspace(-0.5, h - 0.5, n))
    return np.column_stack([u.ravel(), v.ravel()])


class TestFisheyeUndistort:
    def test_inverts_the_model(self):
        rng = np.random.default_rng(0)
        th = rng.uniform(0, np.radians(75), 200)
        ph = rng.uniform(0, 2 * np.pi, 200)
        X = np.column_stack([np.tan(th) * np.cos(ph), np.tan(th) * np.sin(ph), np.ones(200)])
        x_n = fish().undistort(project(X))
        assert np.abs(x_n - X[:, :2]).max() < 1e-9 * np.tan(np.radians(75)) ** 2

    def test_matches_opencv_and_round_trips(self):
        import cv2
        cal, x = fish(), grid()
        x_n = cal.undistort(x)
        ref = cv2.fisheye.undistortPoints(x.reshape(-1, 1, 2), K, D).reshape(-1, 2)
        assert np.abs(x_n - ref).max() < 1e-6 * np.abs(ref).max()
        back = cv2.fisheye.distortPoints(x_n.reshape(-1, 1, 2), K, D).reshape(-1, 2)
        assert np.abs(back - x).max() < 1e-6

    def test_zero_coefficients_are_equidistant_not_pinhole(self):
        x = np.array([[324.0 + 300.0, 236.0]])                 # theta_d = 1 rad
        assert np.allclose(fish(D=np.zeros(4)).undistort(x), [[np.tan(1.0), 0.0]], atol=1e-12)

    def test_scaled_to_keeps_the_model_and_the_rays(self):
        cal = fish(std=np.arange(1.0, 9.0))
        half = cal.scaled_to(320, 240)
        assert half.model == "fisheye" and np.array_equal(half.dist, D)
        x = grid()
        assert np.abs(half.undistort((x + 0.5) / 2 - 0.5) - cal.undistort(x)).max() < 1e-9
        assert np.allclose(half.std, np.r_[0.5, 1.0, 1.5, 2.0, 5:9])

    def test_with_intrinsics_keeps_the_model(self):
        cal = fish()
        k = intrinsics(cal)
        assert k.shape == (8,) and with_intrinsics(cal, k * 1.001).model == "fisheye"

    def test_undistort_jacobian_of_an_equidistant_lens(self):
        cal, x = fish(D=np.zeros(4)), grid(n=5)
        J = undistort_jacobian(cal, x, 4)
        x_n = cal.undistort(x)
        pinhole_fx = -x_n[:, 0] / K[0, 0]          # what the pinhole's analytic rule would say
        assert np.abs(J[:, 0, 0] - pinhole_fx).max() > 0.1 * np.abs(pinhole_fx).max()
        for j in range(4):            # step 1e-3 f: truncation ~1e-6 x curvature
            k = intrinsics(cal)
            h = 1e-3 * k[j]
            kp, km = k.copy(), k.copy()
            kp[j] += h
            km[j] -= h
            fd = (with_intrinsics(cal, kp).undistort(x) - with_intrinsics(cal, km).undistort(x)) / (2 * h)
            assert np.abs(J[:, :, j] - fd).max() < 1e-4 * np.abs(fd).max()


class TestFisheyeValidation:
    def test_needs_four_coefficients(self):
        with pytest.raises(CalibrationError, match="exactly 4 .*got 5"):
            fish(D=np.r_[D, 0.0])

    def test_unknown_model(self):
        with pytest.raises(CalibrationError, match="camera_model must be one of pinhole, fisheye"):
            Calibration(K=K, dist=D, width=640, height=480, model="omni")

    def test_folding_lens(self):
        with pytest.raises(CalibrationError, match=r"k1=-0.5.*folds the image over"):
            fish(D=np.array([-0.5, 0, 0, 0]))

    def test_beyond_the_front_hemisphere(self):
        short = K * [[0.5], [0.5], [1]]           # corners at theta_d = 2.7 rad
        with pytest.raises(CalibrationError, match="beyond 84 deg off the axis"):
            fish(K=short, D=np.zeros(4))


class TestFisheyeFiles:
    @pytest.mark.parametrize("suffix", [".yaml", ".xml", ".json"])
    def test_round_trip(self, tmp_path, suffix):
        p = tmp_path / ("cam" + suffix)
        write_calibration(p, fish(std=np.arange(1.0, 9.0)))
        back = read_calibration(p)
        assert back.model == "fisheye" and np.array_equal(back.dist, D) and back.std.size == 8
        assert np.array_equal(back.K, K) and (back.width, back.height) == SIZE

    def test_absent_model_reads_as_pinhole(self):
        assert read_calibration(CALIB).model == "pinhole"

    def test_fisheye_file_without_distortion(self, tmp_path):
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"camera_model": "fisheye", "camera_matrix": K.tolist(),
                                 "image_width": 640, "image_height": 480}))
        with pytest.raises(CalibrationError, match="fisheye calibration needs distortion"):
            read_calibration(p)

    def test_fisheye_file_with_five_coefficients(self, tmp_path):
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"camera_model": "fisheye", "camera_matrix": K.tolist(),
                                 "distortion_coefficients": [0, 0, 0, 0, 0],
                                 "image_width": 640, "image_height": 480}))
        with pytest.raises(CalibrationError, match="c.json: a fisheye calibration needs exactly 4"):
            read_calibration(p)

    def test_model_must_be_text(self, tmp_path):
        p = tmp_path / "c.json"
        p.write_text(json.dumps({"camera_model": 1, "camera_matrix": K.tolist(),
                                 "image_width": 640, "image_height": 480}))
        with pytest.raises(CalibrationError, match="camera_model must be the text"):
            read_calibration(p)


BOARD = np.zeros((9 * 6, 3))
BOARD[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2)


def point_views(rng, sigma=0.2, n=12):
    """Board points seen by the fisheye camera from n poses (those inside the image), + noise."""
    import cv2
    obj, img = [], []
    for rv, tv in look_poses(rng, n, 7.0, np.array([4, 2.5, 0]), tilt_deg=40, spread=1.2):
        p = cv2.fisheye.projectPoints(BOARD.reshape(-1, 1, 3), rv, tv, K, D)[0].reshape(-1, 2)
        ok = (p > 0).all(1) & (p[:, 0] < SIZE[0] - 1) & (p[:, 1] < SIZE[1] - 1)
        obj.append(BOARD[ok])
        img.append(p[ok] + rng.normal(0, sigma, (ok.sum(), 2)))
    return obj, img


class TestFisheyeCalibrate:
    def test_known_intrinsics(self):
        obj, img = point_views(np.random.default_rng(1))
        r = calibrate_views(obj, img, [f"v{i}" for i in range(len(obj))], SIZE, "fisheye", {}, "test")
        assert r.calibration.model == "fisheye" and r.calibration.std.size == 8
        assert set(r.std_intrinsics) == {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"}
        rms, K1, D1, std, per_view = fisheye.calibrate(obj, img, SIZE)
        assert 0.2 < rms < 0.35                                   # sqrt(2) 0.2 px
        assert np.abs(K1[[0, 1], [0, 1]] / K[[0, 1], [0, 1]] - 1).max() < 0.005
        assert np.abs(K1[:2, 2] - K[:2, 2]).max() < 2.0
        assert np.all(np.abs(intrinsics(fish(K=K1, D=D1)) - intrinsics(fish())) < 5 * std)
        assert per_view.shape == (len(obj),)

    def test_projection_jacobian_columns(self):
        """intrinsics_std takes cv2.fisheye.projectPoints' columns as fx, fy, cx, cy, k1..k4,
        rvec, tvec: checked by central differences."""
        import cv2
        rv, tv = np.array([0.2, -0.3, 0.1]), np.array([-3.0, -2.0, 7.0])
        o = BOARD.reshape(-1, 1, 3)

        def f(p):
            Kp = np.array([[p[0], 0, p[2]], [0, p[1], p[3]], [0, 0, 1]])
            return cv2.fisheye.projectPoints(o, p[11:14], p[14:17], Kp, p[4:8])[0].ravel()
        p0 = np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], D, 0, 0, 0, rv, tv]
        J = cv2.fisheye.projectPoints(o, rv, tv, K, D)[1]
        for j in list(range(8)) + list(range(11, 17)):
            h = 1e-6 * max(abs(p0[j]), 1.0)
            e = np.zeros(17)
            e[j] = h
            fd = (f(p0 + e) - f(p0 - e)) / (2 * h)
            col = j if j < 8 else j - 3
            assert np.abs(J[:, col] - fd).max() < 1e-5 * max(np.abs(fd).max(), 1.0), j

    def test_std_matches_monte_carlo(self):
        rng = np.random.default_rng(2)
        obj, img0 = point_views(rng, sigma=0.0)
        estimated, pred = [], []
        for _ in range(40):
            img = [i + rng.normal(0, 0.3, i.shape) for i in img0]
            _, K1, D1, std, _ = fisheye.calibrate(obj, img, SIZE)
            estimated.append(np.r_[K1[0, 0], K1[1, 1], K1[0, 2], K1[1, 2], D1])
            pred.append(std)
        ratio = np.std(estimated, axis=0, ddof=1) / np.mean(pred, axis=0)
        assert np.all((0.65 < ratio) & (ratio < 1.5)), ratio          # 40 draws: +-11% (1 std)


@pytest.fixture(scope="module")
def fisheye_chessboards(tmp_path_factory):
    import cv2
    rng = np.random.default_rng(4)
    tex, tpu, origin = chessboard_texture(8, 5, px=50)
    outline = np.array([[-2, -2, 0], [9, -2, 0], [9, 6, 0], [-2, 6, 0], [3.5, -2, 0],
                        [3.5, 6, 0], [-2, 2, 0], [9, 2, 0]], float)
    d = tmp_path_factory.mktemp("fisheye_boards")
    paths = []
    for i, (rv, tv) in enumerate(inside_poses(rng, 10, outline, K, D, "fisheye", SIZE, 7.0,
                                              np.array([3.5, 2, 0]), tilt_deg=40, spread=1.0)):
        paths.append(d / f"view{i:02d}.png")
        cv2.imwrite(str(paths[-1]), render(tex, tpu, origin, K, D, "fisheye", rv, tv, SIZE, rng))
    return paths


class TestCalibFisheyeCommand:
    def test_rendered_chessboards_calibrate_to_known_intrinsics(self, fisheye_chessboards, tmp_path):
        out = tmp_path / "fish.yaml"
        r = CliRunner().invoke(cli, ["calib", *map(str, fisheye_chessboards), "--board", "8x5",
                                     "--model", "fisheye", "-o", str(out)], catch_exceptions=False)
        assert r.exit_code == 0, r.output
        cal = read_calibration(out)
        assert cal.model == "fisheye" and cal.dist.size == 4 and cal.std.size == 8
        assert np.abs(np.diag(cal.K)[:2] / np.diag(K)[:2] - 1).max() < 0.005
        assert np.abs(cal.K[:2, 2] - K[:2, 2]).max() < 2.0
        rms = float(r.output.split("RMS reprojection")[1].split()[0])
        assert rms < 0.3
        # rays agree where the boards were seen (the middle 70% of the image; the corners,
        # ~70 deg off the axis, are extrapolated)
        x = (grid() - K[:2, 2]) * 0.7 + K[:2, 2]
        a, b = (np.column_stack([c.undistort(x), np.ones(len(x))]) for c in (cal, fish()))
        ang = np.arccos(np.clip((a * b).sum(1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1), -1, 1))
        assert ang.max() * K[0, 0] < 1.0


def run_json(calib, out):
    r = CliRunner().invoke(cli, ["run", str(SAMPLES / "0004.jpg"), str(SAMPLES / "0005.jpg"),
                                 "--calib", str(calib), "--out", str(out), "--no-crosscheck",
                                 "--json"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


class TestRunTakesFisheyeFiles:
    def test_fisheye_file_close_to_the_pinhole(self, tmp_path):
        """A fisheye lens whose k1..k4 follow tan's series (theta_d = tan theta to 0.04 px over
        the image) is the pinhole: the motion agrees; the equidistant lens (k = 0) does not."""
        pin = read_calibration(CALIB)
        motions = {}
        for name, k in (("series", TAN_SERIES), ("equidistant", np.zeros(4))):
            p = tmp_path / f"{name}.yaml"          # with intrinsics std: the calibration share
            write_calibration(p, Calibration(K=pin.K, dist=k, width=pin.width, height=pin.height,
                                             model="fisheye", std=np.r_[1.0, 1, 1, 1, 1e-3 * np.ones(4)]))
            rep = run_json(p, tmp_path / name)
            assert rep["calibration"][0]["camera_model"] == "fisheye"
            assert rep["estimated_errors"]["shares"]["calibration"]["rotation_std_deg"] > 0
            motions[name] = rep["motion"]
        ref = run_json(CALIB, tmp_path / "pinhole")["motion"]

        def gap(m):
            return (rotation_error_deg(np.array(m["R"]), np.array(ref["R"])),
                    translation_error_deg(np.array(m["translation_direction"]),
                                          np.array(ref["translation_direction"])))
        assert max(gap(motions["series"])) < 0.01
        assert max(gap(motions["equidistant"])) > 0.1

    def test_batch_takes_a_fisheye_file(self, tmp_path):
        import shutil
        pin = read_calibration(CALIB)
        p = tmp_path / "series.json"
        write_calibration(p, Calibration(K=pin.K, dist=TAN_SERIES, width=pin.width,
                                         height=pin.height, model="fisheye"))
        seq = tmp_path / "seq"
        seq.mkdir()
        for name in ("0004.jpg", "0005.jpg"):
            shutil.copy(SAMPLES / name, seq / name)
        r = CliRunner().invoke(cli, ["batch", str(seq), "--calib", str(p), "--out",
                                     str(tmp_path / "out"), "-q", "--no-crosscheck"],
                               catch_exceptions=False)
        assert r.exit_code == 0, r.output
        rep = json.loads((tmp_path / "out" / "seq" / "0004__0005" / "report.json").read_text())
        assert rep["motion"] == run_json(p, tmp_path / "run")["motion"]

"""The COLMAP model export: built with pycolmap.Reconstruction, written with COLMAP's writers,
read back with pycolmap and checked against the scene (synthetic, exact) and against
report.json and the PLY (the bundled real pair)."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pycolmap
import pytest

from twoview_cli.calibration import Calibration, read_calibration
from twoview_cli.colmap import (build_reconstruction, colmap_camera_from_calibration,
                                colmap_image_names, write_reconstruction)
from twoview_cli.errors import InputError, OutputError
from twoview_cli.motion.linalg import rotation_exp
from twoview_cli.outputs import write_outputs
from twoview_cli.pipeline import run_pair
from twoview_cli.report import build_report

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
K = np.array([[900.0, 0.0, 318.3], [0.0, 905.0, 241.7], [0.0, 0.0, 1.0]])


def project(X, K, dist, R=np.eye(3), T=np.zeros(3)):
    """OpenCV projection (pixel centres at integers) of world points X (N, 3)."""
    import cv2
    rvec = cv2.Rodrigues(R)[0]
    x, _ = cv2.projectPoints(X.reshape(-1, 1, 3), rvec, T.astype(float), K, dist)
    return x.reshape(-1, 2)


def synthetic_pair(rng, dist):
    X = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-0.8, 0.8, 50), rng.uniform(3, 6, 50)])
    R = rotation_exp(np.radians([1.0, -4.0, 2.0]))
    T = np.array([-1.0, 0.1, 0.05])
    T /= np.linalg.norm(T)
    cal = Calibration(K, np.asarray(dist, float), 640, 480)
    x1, x2 = project(X, K, cal.dist), project(X, K, cal.dist, R, T)
    colours = rng.integers(0, 256, (50, 3), dtype=np.uint8)
    return cal, R, T, X, x1, x2, colours


class TestColmapCamera:
    def test_models_and_parameter_order(self):
        cases = {"PINHOLE": np.zeros(5), "OPENCV": [0.1, -0.2, 0.001, 0.002],
                 "FULL_OPENCV": [0.1, -0.2, 0.001, 0.002, 0.05, 0.01, 0.0, 0.0]}
        for model, d in cases.items():
            cam = colmap_camera_from_calibration(Calibration(K, np.asarray(d, float), 640, 480), 1)
            assert cam.model.name == model
            assert np.allclose(cam.params[:4], [900.0, 905.0, 318.8, 242.2])   # + 0.5 px
            assert np.allclose(cam.params[4:], np.asarray(d, float)[: len(cam.params) - 4])

    def test_fisheye_is_opencv_fisheye(self):
        d = np.array([0.02, -0.01, 0.003, -0.001])
        cam = colmap_camera_from_calibration(Calibration(K, d, 640, 480, model="fisheye"), 1)
        assert cam.model.name == "OPENCV_FISHEYE"
        assert np.allclose(cam.params, [900.0, 905.0, 318.8, 242.2, *d])
        # COLMAP's own projection equals OpenCV's fisheye one (+0.5 px origin)
        import cv2
        X = np.array([[0.3, -0.2, 1.5], [-0.4, 0.1, 2.0]])
        ours, _ = cv2.fisheye.projectPoints(X[None], np.zeros(3), np.zeros(3), K, d)
        theirs = cam.img_from_cam(X)
        assert np.abs(np.asarray(theirs) - 0.5 - ours[0]).max() < 1e-6

    def test_unrepresentable_calibrations(self):
        skewed = K.copy()
        skewed[0, 1] = 2.0
        with pytest.raises(InputError, match="skew"):
            colmap_camera_from_calibration(Calibration(skewed, np.zeros(5), 640, 480), 1)
        prism = np.zeros(12)
        prism[8] = 1e-3
        with pytest.raises(InputError, match="thin-prism"):
            colmap_camera_from_calibration(Calibration(K, prism, 640, 480), 1)


class TestColmapImageNames:
    def test_one_folder_and_two(self, tmp_path):
        assert colmap_image_names(tmp_path / "a.jpg", tmp_path / "b.jpg") == \
            (tmp_path.resolve(), "a.jpg", "b.jpg")
        root, n1, n2 = colmap_image_names(tmp_path / "x" / "a.jpg", tmp_path / "y" / "a.jpg")
        assert root == tmp_path.resolve() and (n1, n2) == ("x/a.jpg", "y/a.jpg")
        with pytest.raises(InputError):
            colmap_image_names(tmp_path / "a.jpg", tmp_path / "a.jpg")


class TestBuildReconstruction:
    """Noise-free distorted observations: COLMAP's own projection of the written points must
    reproduce them (a wrong half-pixel shift or parameter order would show as >= 0.5 px)."""

    @pytest.mark.parametrize("dist", [np.zeros(5), [0.08, -0.15, 0.002, -0.001],
                                      [0.08, -0.15, 0.002, -0.001, 0.03, 0.01, 0.002, 0.001]])
    @pytest.mark.parametrize("fmt", ["binary", "text"])
    def test_round_trip(self, tmp_path, dist, fmt):
        rng = np.random.default_rng(7)
        cal, R, T, X, x1, x2, colours = synthetic_pair(rng, dist)
        rec = build_reconstruction(("a.png", "b.png"), (cal, cal), R, T, X, x1, x2, colours)
        write_reconstruction(rec, tmp_path)
        back = pycolmap.Reconstruction()
        (back.read_binary if fmt == "binary" else back.read_text)(str(tmp_path))
        im1, im2 = back.find_image_with_name("a.png"), back.find_image_with_name("b.png")
        assert np.allclose(im1.cam_from_world().matrix(), np.hstack([np.eye(3), np.zeros((3, 1))]))
        assert np.allclose(im2.cam_from_world().rotation.matrix(), R, atol=1e-12)
        assert np.allclose(im2.cam_from_world().translation, T, atol=1e-12)
        assert back.num_points3D() == len(X)
        for p in back.points3D.values():
            el = {e.image_id: e.point2D_idx for e in p.track.elements}
            j = el[im1.image_id]
            assert el[im2.image_id] == j and np.allclose(p.xyz, X[j], atol=1e-12)
            assert np.array_equal(p.color, colours[j])
            for im, x in ((im1, x1), (im2, x2)):
                assert np.allclose(im.points2D[j].xy, x[j] + 0.5, atol=1e-12)
                assert np.allclose(im.project_point(p.xyz), x[j] + 0.5, atol=1e-6)
            assert p.error < 1e-6
        assert np.isclose(im1.camera.mean_focal_length(), 902.5)


@pytest.fixture(scope="module")
def pair45():
    cal = read_calibration(CALIB)
    return run_pair(SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", cal)


class TestWriteOutputsColmap:
    def test_model_against_report_and_ply(self, pair45, tmp_path):
        import open3d as o3d
        report = build_report(pair45)
        paths = write_outputs(pair45, tmp_path, report, colmap=True)
        rep = json.loads((tmp_path / "report.json").read_text())
        model = tmp_path / "colmap" / "sparse" / "0"
        assert paths["colmap_model"] == model and rep["outputs"]["colmap_model"] == str(model)
        rec = pycolmap.Reconstruction(str(model))
        im1, im2 = (rec.find_image_with_name(n) for n in ("0004.jpg", "0005.jpg"))
        assert rep["colmap"]["image_path"] == str(SAMPLES.resolve())
        R, T = np.array(rep["motion"]["R"]), np.array(rep["motion"]["translation_direction"])
        assert np.allclose(im2.cam_from_world().rotation.matrix(), R, atol=1e-12)
        assert np.allclose(im2.cam_from_world().translation, T, atol=1e-12)
        assert np.allclose(im1.cam_from_world().translation, 0)
        # the same points as the PLY (whose last two vertices are the camera centres)
        ply = np.asarray(o3d.io.read_point_cloud(str(tmp_path / "points.ply")).points)[:-2]
        ids = sorted(rec.points3D)
        xyz = np.array([rec.points3D[i].xyz for i in ids])
        assert len(xyz) == rep["point_cloud"]["points"] == rep["colmap"]["points"] == len(ply)
        assert np.allclose(np.sort(xyz, 0), np.sort(ply, 0), atol=1e-12)
        # COLMAP's reprojection error of each point is our residual (d_i, d'_i) in pixels, up to
        # the focal anisotropy (focal units -> px with the mean focal length)
        m = pair45.motion
        ok = np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
        f1, f2 = np.mean(pair45.calib1.focal_px), np.mean(pair45.calib2.focal_px)
        order = np.argsort([rec.points3D[i].track.elements[0].point2D_idx for i in ids])
        err = np.array([rec.points3D[i].error for i in ids])[order]
        pred = 0.5 * (m.residuals[ok, 0] * f1 + m.residuals[ok, 1] * f2)
        fx, fy = pair45.calib1.focal_px
        assert np.allclose(err, pred, rtol=1.1 * abs(fx - fy) / min(fx, fy), atol=1e-9)
        # observations are the raw samples + 0.5
        used = np.flatnonzero(pair45.used)[ok]
        xy1 = np.array([im1.points2D[j].xy for j in range(im1.num_points2D())])
        assert np.allclose(xy1, pair45.x1_px[used] + 0.5, atol=1e-12)

    def test_negative_depths_are_not_exported(self, pair45, tmp_path):
        m = pair45.motion
        ok = np.isfinite(m.points1).all(1) & (m.depths > 0).all(1)
        behind = np.flatnonzero(ok)[:7]
        depths = m.depths.copy()
        depths[behind, 1] = -1.0
        bad = replace(pair45, motion=replace(m, depths=depths))
        report = build_report(bad)
        write_outputs(bad, tmp_path, report, colmap=True)
        rec = pycolmap.Reconstruction(str(tmp_path / "colmap" / "sparse" / "0"))
        assert rec.num_points3D() == report["point_cloud"]["points"] == ok.sum() - 7
        gone = {tuple(np.round(m.points1[i], 12)) for i in behind}
        assert not gone & {tuple(np.round(p.xyz, 12)) for p in rec.points3D.values()}

    def test_stale_model_removed_and_failure_leaves_folder(self, pair45, tmp_path, monkeypatch):
        import twoview_cli.outputs as outputs_module
        write_outputs(pair45, tmp_path, build_report(pair45), colmap=True)
        before = (tmp_path / "report.json").read_bytes()

        def disk_full(*args, **kwargs):
            raise OSError(28, "No space left on device")
        with monkeypatch.context() as m:
            m.setattr(outputs_module, "write_ply", disk_full)
            with pytest.raises(OutputError):
                write_outputs(pair45, tmp_path, build_report(pair45), colmap=True)
        assert (tmp_path / "report.json").read_bytes() == before
        assert (tmp_path / "colmap" / "sparse" / "0" / "points3D.bin").is_file()
        write_outputs(pair45, tmp_path, build_report(pair45))          # without --colmap
        assert not (tmp_path / "colmap").exists()
        assert "colmap_model" not in json.loads((tmp_path / "report.json").read_text())["outputs"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["flow.png", "points.ply", "report.html",
                                                              "report.json"]

"""PLY (numpy, Open3D's layout), the optional Open3D steps, background imports, and flow.png."""

import numpy as np
import pytest

from twoview_cli.errors import InputError
from twoview_cli.export import (CLASSES, OKABE_ITO, Cloud, CloudOptions, ply_bytes, prepare_cloud,
                                thin_arrows, write_flow_overlay, write_ply)


def _body(data: bytes) -> bytes:
    return data[data.index(b"end_header\n") + len(b"end_header\n"):]


def _header(data: bytes) -> list[str]:
    return [ln for ln in data[: data.index(b"end_header\n")].decode().splitlines()
            if not ln.startswith("comment")]


class TestPlyBytes:
    @pytest.mark.parametrize("with_normals", [False, True])
    def test_same_bytes_as_open3d(self, tmp_path, with_normals):
        import open3d as o3d
        rng = np.random.default_rng(3)
        pts = rng.normal(size=(57, 3))
        col = rng.integers(0, 256, (57, 3), dtype=np.uint8)
        nrm = rng.normal(size=(57, 3)) if with_normals else None
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        pc.colors = o3d.utility.Vector3dVector(col / 255.0)
        if with_normals:
            pc.normals = o3d.utility.Vector3dVector(nrm)
        o3d.io.write_point_cloud(str(tmp_path / "o3d.ply"), pc, write_ascii=False, compressed=False)
        theirs, ours = (tmp_path / "o3d.ply").read_bytes(), ply_bytes(pts, col, nrm)
        assert _header(ours) == _header(theirs)        # all but the comment line
        assert _body(ours) == _body(theirs)
        (tmp_path / "ours.ply").write_bytes(ours)
        back = o3d.io.read_point_cloud(str(tmp_path / "ours.ply"))
        assert np.array_equal(np.asarray(back.points), pts)
        assert np.array_equal(np.round(np.asarray(back.colors) * 255).astype(np.uint8), col)
        assert back.has_normals() == with_normals

    def test_empty(self):
        data = ply_bytes(np.zeros((0, 3)), np.zeros((0, 3), np.uint8))
        assert b"element vertex 0\n" in data and _body(data) == b""


class TestWritePly:
    def test_camera_centres_appended(self, tmp_path):
        rng = np.random.default_rng(4)
        pts = rng.normal(size=(10, 3))
        cloud = Cloud(keep=np.ones(10, bool), points=pts,
                      colours=np.full((10, 3), 7, np.uint8), normals=None, outliers=0)
        n = write_ply(tmp_path / "p.ply", cloud, np.array([[0.0, 0, 0], [1.0, 0, 0]]))
        rec = np.frombuffer(_body((tmp_path / "p.ply").read_bytes()),
                            dtype=[("p", "<f8", 3), ("c", "u1", 3)])
        assert n == 12 == len(rec)
        assert np.array_equal(rec["p"][:10], pts) and np.array_equal(rec["p"][10:], [[0, 0, 0], [1, 0, 0]])
        assert np.array_equal(rec["c"][10:], [[255, 0, 0], [0, 255, 0]])


class TestPrepareCloud:
    def test_default_needs_no_open3d(self):
        rng = np.random.default_rng(5)
        pts = rng.normal(size=(30, 3))
        c = prepare_cloud(pts, np.zeros((30, 3), np.uint8))
        assert c.keep.all() and c.outliers == 0 and c.normals is None
        assert np.array_equal(c.points, pts)

    def test_outliers_removed_and_counted(self):
        rng = np.random.default_rng(6)
        blob = rng.normal(scale=0.05, size=(400, 3)) + [0, 0, 5]
        far = np.array([[3.0, 0, 5], [0, -3, 6], [-2, 2, 9], [0, 0, 20]])
        pts = np.vstack([blob, far])
        col = rng.integers(0, 256, (len(pts), 3), dtype=np.uint8)
        c = prepare_cloud(pts, col, CloudOptions(remove_outliers=True))
        assert not c.keep[400:].any()                       # every flyaway point goes
        assert c.outliers == (~c.keep).sum() and c.outliers < 0.05 * len(pts)
        assert np.array_equal(c.points, pts[c.keep]) and np.array_equal(c.colours, col[c.keep])

    def test_normals_of_a_plane_face_camera_1(self):
        rng = np.random.default_rng(8)
        xy = rng.uniform(-1, 1, (300, 2))
        n = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
        # the plane n . X = -4 in front of the camera (z ~ 4); its normal towards the origin is n
        z = (-4.0 - n[0] * xy[:, 0] - n[1] * xy[:, 1]) / n[2]
        pts = np.column_stack([xy, z])
        c = prepare_cloud(pts, np.zeros((300, 3), np.uint8), CloudOptions(normals=True))
        assert c.normals.shape == (300, 3)
        assert np.allclose(c.normals @ n, 1.0, atol=1e-9)


def _inside_samples(p, q, w, h):
    """200 points along segment pq (2,) -> (2,), those inside a w x h picture (k, 2)."""
    t = np.linspace(0, 1, 200)[:, None]
    a = p + t * (q - p)
    return a[(a[:, 0] >= 0) & (a[:, 0] < w) & (a[:, 1] >= 0) & (a[:, 1] < h)]


def _sample_distance(a, b):
    """The least distance between two sample sets (k, 2), (m, 2); inf when one is empty."""
    return np.min(np.linalg.norm(a[:, None] - b[None], axis=2), initial=np.inf)


def _box_gap(a, b):
    """The distance between the bounding boxes of two non-empty sample sets: a lower bound
    of _sample_distance(a, b)."""
    return float(np.linalg.norm(np.maximum(0, np.maximum(a.min(0) - b.max(0), b.min(0) - a.max(0)))))


class TestThinArrows:
    def test_kept_arrows_do_not_touch_in_the_picture(self):
        rng = np.random.default_rng(9)
        gx, gy = np.meshgrid(np.arange(10, 300, 20.0), np.arange(10, 200, 20.0))
        a = np.column_stack([gx.ravel(), gy.ravel()])
        b = a + rng.normal(scale=30, size=a.shape)          # long arrows: many would cross
        kept = thin_arrows(a, b, (200, 300), 20.0, clearance=3)
        assert 0 < len(kept) < len(a)
        # the parts inside the picture, sampled; pairs whose boxes are over 2 px apart pass
        # without the full distance (the box gap bounds it from below)
        seg = [_inside_samples(a[k], b[k], 300, 200) for k in kept]
        for i in range(len(kept)):
            for j in range(i + 1, len(kept)):
                if len(seg[i]) and len(seg[j]) and _box_gap(seg[i], seg[j]) > 2.0:
                    continue
                assert _sample_distance(seg[i], seg[j]) > 2.0

    def test_short_arrows_all_kept(self):
        gx, gy = np.meshgrid(np.arange(10, 300, 20.0), np.arange(10, 200, 20.0))
        a = np.column_stack([gx.ravel(), gy.ravel()])
        assert len(thin_arrows(a, a + [5.0, 3.0], (200, 300), 20.0)) == len(a)


class TestFlowOverlay:
    def test_picture_with_title_legend_and_palette(self, tmp_path):
        import cv2
        rng = np.random.default_rng(10)
        gx, gy = np.meshgrid(np.arange(8, 800, 40.0), np.arange(8, 600, 40.0))
        x1 = np.column_stack([gx.ravel(), gy.ravel()])
        x2 = x1 + [12.0, -4.0]
        cls = rng.choice(["used", "robust_outlier", "forward_backward", "out_of_image"], len(x1))
        counts = {"sampled": len(x1), "used": int((cls == "used").sum()),
                  "rejected": {k: int((cls == k).sum())
                               for k in ("out_of_image", "forward_backward", "robust_outlier")}}
        pic = np.full((300, 400, 3), 128, np.uint8)
        n = write_flow_overlay(tmp_path / "f.png", pic, 0.5, x1, x2, cls, counts, "a.jpg -> b.jpg")
        img = cv2.imread(str(tmp_path / "f.png"))[:, :, ::-1]
        assert img.shape[1] == 400 and img.shape[0] > 300               # title and legend bars
        assert n == int((cls != "out_of_image").sum())                  # short arrows: all drawn
        colours = {tuple(c) for c in img.reshape(-1, 3)}
        for k in ("used", "robust_outlier", "forward_backward", "out_of_image"):
            assert OKABE_ITO[CLASSES[k][1]] in colours, k
        assert (255, 0, 0) not in colours and (0, 255, 0) not in colours

    def test_unknown_class_is_refused(self, tmp_path):
        x = np.array([[10.0, 10.0], [20.0, 20.0]])
        with pytest.raises(InputError, match="forward_back"):
            write_flow_overlay(tmp_path / "f.png", np.zeros((40, 40, 3), np.uint8), 1.0, x, x + 1,
                               np.array(["used", "forward_back"]), {}, "t")
        assert not (tmp_path / "f.png").exists()

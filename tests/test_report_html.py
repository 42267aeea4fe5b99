"""The HTML reports without a browser: the 3-D view's geometry and data (as viewer.js reads
it), the PLY reader, the vendored three.js bundle and the viewer, report.html in the run's set
and --no-html, the page size for 100k points.  (In the browser: test_report_browser.py.)"""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.cli.main import cli
from twoview_cli.export import ply_bytes
from twoview_cli.motion.linalg import rotation_exp
from twoview_cli.report import threejs
from twoview_cli.report.html import pair_cameras, run_html
from twoview_cli.report.model import model_view, read_ply
from twoview_cli.report.page import script_json
from twoview_cli.report.scene3d import (MAX_VIEW_POINTS, CameraView, b64, frustum_corners,
                                        scene_view, segments, subsample)
from twoview_cli.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"


def invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture
def pair45(bundled_run):
    """The output folder of the default run on 0004-0005 (conftest.bundled_run)."""
    r, out = bundled_run
    assert r.exit_code == 0, r.output
    return out


def random_camera(rng, name="c") -> CameraView:
    K = np.array([[800.0, 0, 330], [0, 780, 250], [0, 0, 1]])
    return CameraView(name=name, R=rotation_exp(rng.normal(size=3)), t=rng.normal(size=3), K=K,
                      size=(640, 480))


class TestFrustumCorners:
    def test_corners_project_to_the_image_corners(self):
        rng = np.random.default_rng(1)
        cam = random_camera(rng)
        x = frustum_corners(cam, 2.5) @ cam.R.T + cam.t              # camera coordinates
        assert np.allclose(x[:, 2], 2.5, atol=1e-12)
        uv = (x @ cam.K.T)[:, :2] / x[:, 2:]
        assert np.allclose(uv, [[0, 0], [640, 0], [640, 480], [0, 480]], atol=1e-9)

    def test_centre_maps_to_the_origin(self):
        cam = random_camera(np.random.default_rng(2))
        assert np.allclose(cam.R @ cam.centre + cam.t, 0, atol=1e-12)


class TestSubsample:
    def test_at_most_the_limit_distinct_and_repeatable(self):
        idx = subsample(100_000)
        assert len(idx) == MAX_VIEW_POINTS and len(np.unique(idx)) == len(idx)
        assert idx.max() < 100_000 and np.array_equal(idx, subsample(100_000))

    def test_small_clouds_whole(self):
        assert np.array_equal(subsample(10), np.arange(10))


def decode(text: str, dtype: str, n: int) -> np.ndarray:
    """viewer.js's reading of a b64 array: (n, 3) of dtype."""
    return np.frombuffer(base64.b64decode(text), dtype).reshape(n, 3)


def pairs(flat: list[float]) -> np.ndarray:
    """A line layer's segments as (k, 2, 3): both ends of each."""
    return np.asarray(flat, float).reshape(-1, 2, 3)


class TestB64:
    def test_round_trip(self):
        v = np.random.default_rng(3).normal(size=(19, 3))
        assert np.allclose(decode(b64(v, "<f4"), "<f4", 19), v, rtol=1e-7)
        c = np.random.default_rng(3).integers(0, 256, (19, 3))
        assert np.array_equal(decode(b64(c, "u1"), "u1", 19), c)


class TestSegments:
    def test_polylines_to_segment_pairs(self):
        a = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0.0]])
        b = np.array([[5, 5, 5], [6, 6, 6.0]])
        got = pairs(segments([a, b, a[:1]]))          # a single point draws nothing
        assert np.array_equal(got, [[a[0], a[1]], [a[1], a[2]], [b[0], b[1]]])
        assert segments([]) == []


class TestSceneView:
    def scene(self, rng, n=50):
        cams = [random_camera(rng, "a"), random_camera(rng, "b")]
        pts = rng.normal(size=(n, 3)) + [0, 0, 5]
        cols = rng.integers(0, 256, (n, 3))
        return cams, pts, cols, scene_view(cams, pts, cols)

    def test_layers_and_their_data(self):
        """The points decode (as viewer.js decodes them) to the points and their colours; one
        line layer per camera, then the baseline between the centres; valid JSON for the page."""
        cams, pts, cols, fig = self.scene(np.random.default_rng(4))
        v = fig.view
        assert v["points"]["name"] == "points (50 of 50)" and v["points"]["n"] == 50
        assert np.allclose(decode(v["points"]["xyz"], "<f4", 50), pts, rtol=1e-6)
        assert np.array_equal(decode(v["points"]["rgb"], "u1", 50), cols)
        assert [ln["name"] for ln in v["lines"]] == ["a", "b", "baseline"]
        assert [ln["dashed"] for ln in v["lines"]] == [False, False, True]
        assert np.allclose(pairs(v["lines"][2]["segments"]), [[cams[0].centre, cams[1].centre]])
        assert json.loads(script_json(v)) == v

    def test_frustum_lines_join_the_centre_and_the_image_corners(self):
        rng = np.random.default_rng(10)
        cams, _, _, fig = self.scene(rng)
        seg = pairs(fig.view["lines"][0]["segments"])
        c = cams[0].centre
        depth = np.linalg.norm(cams[1].centre - c) / 3               # _frustum_depth: 2 cameras
        k = frustum_corners(cams[0], depth)
        assert len(seg) == 4 + 4 + 2                                  # rays, rectangle, up tick
        assert np.allclose(seg[:4, 0], c) and np.allclose(seg[:4, 1], k)
        assert np.allclose(seg[4:8, 0], k) and np.allclose(seg[4:8, 1], np.roll(k, -1, axis=0))

    def test_looks_from_behind_the_first_camera_at_the_whole_scene(self):
        """The view direction (target to eye) points backwards along camera 1's optical axis,
        image up is up, and every camera centre lies in the box the view fits."""
        cams, pts, _, fig = self.scene(np.random.default_rng(11))
        look = fig.view["view"]
        d, up, target = (np.array(look[k]) for k in ("direction", "up", "target"))
        assert np.isclose(np.linalg.norm(d), 1) and d @ cams[0].R[2] < 0
        assert np.allclose(up, -cams[0].R[1])
        for c in cams:
            assert np.abs(c.centre - target).max() <= look["radius"]

    def test_non_finite_points_dropped(self):
        rng = np.random.default_rng(5)
        pts = rng.normal(size=(20, 3))
        pts[3] = np.nan
        fig = scene_view([random_camera(rng)], pts, rng.integers(0, 256, (20, 3)))
        assert fig.total == 19 and fig.shown == 19 and fig.view["points"]["n"] == 19

    def test_subsampled_to_the_limit(self):
        rng = np.random.default_rng(12)
        pts = rng.normal(size=(MAX_VIEW_POINTS + 500, 3))
        fig = scene_view([random_camera(rng)], pts, rng.integers(0, 256, (len(pts), 3)))
        got = decode(fig.view["points"]["xyz"], "<f4", fig.view["points"]["n"])
        assert fig.shown == MAX_VIEW_POINTS and fig.total == len(pts)
        assert np.allclose(got, pts[subsample(len(pts))].astype("<f4"))

    def test_pure_rotation_without_points(self):
        rng = np.random.default_rng(6)
        cam = random_camera(rng)
        fig = scene_view([cam, CameraView("b", rotation_exp([0, 0.1, 0]) @ cam.R,
                                          rotation_exp([0, 0.1, 0]) @ cam.t, cam.K, cam.size)],
                         None, None)
        look = fig.view["view"]
        assert fig.total == 0 and fig.view["points"] is None
        assert np.isfinite([*look["target"], *look["direction"], look["radius"]]).all()
        assert look["radius"] > 0


class TestModelView:
    def test_one_frustum_per_camera_and_the_path(self):
        rng = np.random.default_rng(7)
        R = np.array([rotation_exp(rng.normal(size=3) * 0.1) for _ in range(4)])
        t = rng.normal(size=(4, 3))
        fig = model_view(["a", "b", "c", "d"], R, t, rng.normal(size=(30, 3)),
                         rng.integers(0, 256, (30, 3)))
        names = [ln["name"] for ln in fig.view["lines"]]
        assert fig.view["points"]["name"] == "points (30 of 30)"
        assert names == ["a", "b", "c", "d", "camera path"]
        centres = np.array([-r.T @ tt for r, tt in zip(R, t)])
        path = pairs(fig.view["lines"][-1]["segments"])
        assert np.allclose(path[:, 0], centres[:-1], atol=1e-12)
        assert np.allclose(path[:, 1], centres[1:], atol=1e-12)


class TestReadPly:
    def test_binary_round_trip(self, tmp_path):
        rng = np.random.default_rng(8)
        pts, cols = rng.normal(size=(40, 3)), rng.integers(0, 256, (40, 3)).astype(np.uint8)
        (tmp_path / "p.ply").write_bytes(ply_bytes(pts, cols, rng.normal(size=(40, 3))))
        p, c = read_ply(tmp_path / "p.ply")
        assert np.array_equal(p, pts) and np.array_equal(c, cols)

    def test_ascii_without_colours(self, tmp_path):
        body = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n" \
               "property float z\nend_header\n1 2 3\n4 5 6\n"
        (tmp_path / "a.ply").write_text(body)
        p, c = read_ply(tmp_path / "a.ply")
        assert np.array_equal(p, [[1, 2, 3], [4, 5, 6]]) and c is None

    def test_truncated_and_not_ply(self, tmp_path):
        data = ply_bytes(np.zeros((10, 3)), np.zeros((10, 3), np.uint8))
        (tmp_path / "t.ply").write_bytes(data[:-7])
        (tmp_path / "n.ply").write_bytes(b"hello")
        (tmp_path / "l.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                                         b"property list uchar int idx\nend_header\n")
        (tmp_path / "f.ply").write_bytes(b"ply\nformat ascii 1.0\nelement face 1\nproperty float x\n"
                                         b"element vertex 1\nproperty float x\nend_header\n1\n1\n")
        for name in ("t.ply", "n.ply", "l.ply", "f.ply"):
            with pytest.raises(InputError):
                read_ply(tmp_path / name)


class TestThreeBundle:
    def test_vendored_bundle_is_the_recorded_one(self):
        """The bundle's banner, the version and revision recorded in threejs.py and the sha256 in
        vendor/README.md agree, three.js's own REVISION constant is in it; its MIT licence is
        beside it; bundle and viewer are safe inside a <script> element."""
        import hashlib
        got = threejs.viewer_scripts()
        raw = threejs.vendored(threejs.BUNDLE).read_bytes()
        assert got.version == threejs.VERSION == threejs.header_version(raw.decode())
        assert threejs.VERSION.split(".")[1] == threejs.REVISION
        assert f'"{threejs.REVISION}"' in raw.decode()              # three.js's REVISION
        assert got.three == raw.decode().replace("</script", "<\\/script")
        readme = threejs.vendored("README.md").read_text()
        assert hashlib.sha256(raw).hexdigest() in readme
        assert f"{threejs.NPM_PACKAGE}@{threejs.VERSION}" in readme
        assert "MIT License" in threejs.vendored(threejs.LICENSE).read_text()
        for js in (got.three, got.viewer):
            # inside <script>, "<!--" then "<script" would make the parser skip the closing tag
            assert "</script" not in js and "<!--" not in js and "<script" not in js.lower()

    def test_nothing_fetched_and_every_name_bundled(self):
        """Neither the bundle nor the viewer can fetch (no fetch, XMLHttpRequest, dynamic
        import; the bundle's one URL is the XHTML namespace), and every THREE.x the viewer
        uses is exported by the bundle's entry file and defined in the bundle."""
        got = threejs.viewer_scripts()
        for js in (got.three, got.viewer):
            assert not re.search(r"\bfetch\(|XMLHttpRequest|\bimport\(|new Worker", js)
        assert set(re.findall(r"https?://[^\s\"'`]+", got.three)) == {"http://www.w3.org/1999/xhtml"}
        assert not re.search(r"https?:", got.viewer)
        entry = threejs.vendored("three-entry.js").read_text()
        exported = set(re.findall(r"\b[A-Z]\w+", entry.split("export", 1)[1]))
        used = set(re.findall(r"THREE\.(\w+)", got.viewer))
        assert used and used <= exported
        assert all(re.search(rf"\b{name}:\(\)=>", got.three) for name in used)

    def test_installed_as_package_data(self):
        """pyproject.toml's package-data names every file threejs.py reads (an installed
        twoview has nothing else)."""
        import tomllib
        data = tomllib.loads((ROOT / "pyproject.toml").read_text())
        listed = data["tool"]["setuptools"]["package-data"]["twoview_cli.report"]
        assert {threejs.VIEWER, f"vendor/{threejs.BUNDLE}", f"vendor/{threejs.LICENSE}",
                "vendor/README.md"} <= set(listed)

    def test_a_missing_or_other_bundle_fails_clearly(self, tmp_path, monkeypatch):
        from twoview_cli.errors import OutputError
        (tmp_path / "vendor").mkdir()
        (tmp_path / "vendor" / threejs.BUNDLE).write_text("/*! three.js r186 (npm three@0.186.0) */")
        for root in (tmp_path / "missing", tmp_path):
            monkeypatch.setattr(threejs, "vendored", lambda name, r=root: r / "vendor" / name)
            threejs.viewer_scripts.cache_clear()
            with pytest.raises(OutputError, match="--no-html"):
                threejs.viewer_scripts()
        monkeypatch.undo()
        threejs.viewer_scripts.cache_clear()


class TestRunHtml:
    def test_written_with_the_set(self, pair45):
        rep = json.loads((pair45 / "report.json").read_text())
        page = (pair45 / "report.html").read_text()
        assert rep["outputs"]["report_html"] == str(pair45 / "report.html")
        assert rep["options"]["html"] is True
        assert "well conditioned" in page or "DEGENERATE" in page
        assert page.count('id="three-js"') == 1 and not re.search(r"<script[^>]+src=", page)
        markup = re.sub(r'<script type="text/plain" id="three-js".*?</script>', "", page,
                        flags=re.S)                  # three.js names the XHTML namespace
        assert len(markup) < len(page) - 500_000 and 'id="three-js"' not in markup
        assert not re.search(r"https?:", markup)
        assert threejs.viewer_scripts().viewer in page

    def test_no_html(self, pair45, tmp_path):
        out = tmp_path / "o"
        r = invoke(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                    "--out", out, "--no-html", "--no-crosscheck", "--grid", "16x12"])
        assert r.exit_code == 0, r.output
        rep = json.loads((out / "report.json").read_text())
        assert not (out / "report.html").exists() and "report_html" not in rep["outputs"]
        assert rep["options"]["html"] is False

    def test_under_5_mb_for_100k_points(self, pair45):
        rep = json.loads((pair45 / "report.json").read_text())
        rng = np.random.default_rng(9)
        pts = rng.normal(size=(100_000, 3)) + [0, 0, 6]
        page = run_html(rep, (pair45 / "flow.png").read_bytes(), pts,
                        rng.integers(0, 256, (100_000, 3)), threejs.viewer_scripts())
        assert len(page.encode()) <= 5_000_000
        assert f"Showing {MAX_VIEW_POINTS} of 100000 points" in page

    def test_cameras_from_the_report(self, pair45):
        rep = json.loads((pair45 / "report.json").read_text())
        c1, c2 = pair_cameras(rep)
        assert np.allclose(c1.centre, 0) and np.isclose(np.linalg.norm(c2.centre), 1)
        assert c2.size == (1536, 1024)

    def test_without_translation_errors_or_structure(self, pair45):
        """A pure rotation by another algorithm: no T, no error estimates, no points, no
        cross-check or configuration; the page says so instead of failing."""
        rep = json.loads((pair45 / "report.json").read_text())
        rep["motion"].update(translation_direction=None, linear=None)
        rep["estimated_errors"].update({k: None for k in (
            "E_rel", "T_rel", "R_rel", "rotation_std_deg", "rotation_angle_std_deg",
            "translation_direction_std_deg", "eigenvalue_ratio")})
        rep["image_error"].update(focal_units=None, pixels=None)
        rep.update(crosscheck=None, configuration=None)
        page = run_html(rep, (pair45 / "flow.png").read_bytes(), None, None,
                        threejs.viewer_scripts())
        assert "T ~ 0 (vanishes)" in page and "no error estimate" in page
        assert "No cross-check" in page and "All 0 points shown" in page


class TestBatchHtml:
    def test_unreadable_reconstruction_said_on_the_page(self, tmp_path):
        from twoview_cli.batch.record import PairSummary
        from twoview_cli.report.batch_html import batch_html
        rec = tmp_path / "seq" / "reconstruction"
        rec.mkdir(parents=True)
        (rec / "cameras.json").write_text("{not json")
        (rec / "points.ply").write_bytes(ply_bytes(np.zeros((3, 3)), np.zeros((3, 3), np.uint8)))
        s = PairSummary.failed(folder="seq", image1="a.jpg", image2="b.jpg",
                               out_dir=str(tmp_path / "seq" / "a__b"), error="image a.jpg is corrupt")
        page = batch_html(tmp_path, [s.columns()], [], {"pairs": 1, "failed": 1}, {}, {})
        assert "not a readable cameras.json" in page and 'id="three-js"' not in page
        assert '<tr class="failed">' in page and "image a.jpg is corrupt" in page
        assert "<a " not in page                         # nothing to link to

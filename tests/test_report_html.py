"""The HTML reports without a browser: the 3-D figure's geometry and its validity as a plotly
figure, the PLY reader, the vendored plotly.js bundle, report.html in the run's set and
--no-html, the page size for 100k points.  (In the browser: test_report_browser.py.)"""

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
from twoview_cli.report import plotlyjs
from twoview_cli.report.html import pair_cameras, run_html
from twoview_cli.report.model import model_figure, read_ply
from twoview_cli.report.scene3d import (MAX_VIEW_POINTS, CameraView, frustum_corners,
                                        scene_figure, subsample, typed_array)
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


class TestTypedArray:
    def test_round_trip(self):
        v = np.random.default_rng(3).normal(size=57)
        d = typed_array(v)
        back = np.frombuffer(base64.b64decode(d["bdata"]), "<f4")
        assert d["dtype"] == "f4" and np.allclose(back, v, rtol=1e-7)


class TestSceneFigure:
    def test_is_a_valid_plotly_figure(self):
        import plotly.graph_objects as go              # a dependency: validates the schema
        rng = np.random.default_rng(4)
        cams = [random_camera(rng, "a"), random_camera(rng, "b")]
        fig = scene_figure(cams, rng.normal(size=(50, 3)) + [0, 0, 5],
                           rng.integers(0, 256, (50, 3)))
        go.Figure(data=fig.data, layout=fig.layout)          # raises on a wrong property
        assert [t["name"] for t in fig.data] == ["points (50 of 50)", "a", "b", "baseline"]

    def test_non_finite_points_dropped(self):
        rng = np.random.default_rng(5)
        pts = rng.normal(size=(20, 3))
        pts[3] = np.nan
        fig = scene_figure([random_camera(rng)], pts, rng.integers(0, 256, (20, 3)))
        assert fig.total == 19 and fig.shown == 19

    def test_pure_rotation_without_points(self):
        rng = np.random.default_rng(6)
        cam = random_camera(rng)
        fig = scene_figure([cam, CameraView("b", rotation_exp([0, 0.1, 0]) @ cam.R,
                                            rotation_exp([0, 0.1, 0]) @ cam.t, cam.K, cam.size)],
                           None, None)
        assert fig.total == 0 and all(t["mode"] != "markers" for t in fig.data)
        assert all(np.isfinite(r["range"]).all() for r in
                   (fig.layout["scene"][f"{a}axis"] for a in "xyz"))


class TestModelFigure:
    def test_one_frustum_per_camera_and_the_path(self):
        rng = np.random.default_rng(7)
        R = np.array([rotation_exp(rng.normal(size=3) * 0.1) for _ in range(4)])
        t = rng.normal(size=(4, 3))
        fig = model_figure(["a", "b", "c", "d"], R, t, rng.normal(size=(30, 3)),
                           rng.integers(0, 256, (30, 3)))
        names = [tr["name"] for tr in fig.data]
        assert names == ["points (30 of 30)", "a", "b", "c", "d", "camera path"]
        path = np.array([fig.data[-1][a] for a in "xyz"], dtype=float).T[:-1]   # None at the end
        assert np.allclose(path, [-r.T @ tt for r, tt in zip(R, t)], atol=1e-12)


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


class TestPlotlyBundle:
    def test_vendored_bundle_is_the_recorded_one(self):
        """The file's header, the version recorded in plotlyjs.py and the sha256 in
        vendor/README.md agree; its MIT licence is beside it; and it is the plotly.js of the
        installed plotly, whose graph_objects validate the figures above."""
        import hashlib
        import plotly
        version, js = plotlyjs.plotly_bundle()
        raw = plotlyjs.vendored(plotlyjs.BUNDLE).read_bytes()
        assert version == plotlyjs.VERSION == plotlyjs.header_version(raw.decode())
        assert js == raw.decode().replace("</script", "<\\/script") and "</script" not in js
        # inside <script>, "<!--" then "<script" would make the parser skip the closing tag
        assert "<!--" not in js.lower() and "<script" not in js.lower()
        readme = plotlyjs.vendored("README.md").read_text()
        assert hashlib.sha256(raw).hexdigest() in readme and plotlyjs.NPM_PACKAGE in readme
        assert "MIT License" in plotlyjs.vendored(plotlyjs.LICENSE).read_text()
        full = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
        assert f"plotly.js v{version}\n" in full.read_text()[:200]

    def test_a_missing_or_other_bundle_fails_clearly(self, tmp_path, monkeypatch):
        from twoview_cli.errors import OutputError
        (tmp_path / "vendor").mkdir()
        (tmp_path / "vendor" / plotlyjs.BUNDLE).write_text("/* plotly.js v9.9.9 */")
        for root in (tmp_path / "missing", tmp_path):
            monkeypatch.setattr(plotlyjs, "vendored", lambda name, r=root: r / "vendor" / name)
            plotlyjs.plotly_bundle.cache_clear()
            with pytest.raises(OutputError, match="--no-html"):
                plotlyjs.plotly_bundle()
        monkeypatch.undo()
        plotlyjs.plotly_bundle.cache_clear()


class TestRunHtml:
    def test_written_with_the_set(self, pair45):
        rep = json.loads((pair45 / "report.json").read_text())
        page = (pair45 / "report.html").read_text()
        assert rep["outputs"]["report_html"] == str(pair45 / "report.html")
        assert rep["options"]["html"] is True
        assert "well conditioned" in page or "DEGENERATE" in page
        assert page.count('id="plotly-js"') == 1 and not re.search(r"<script[^>]+src=", page)
        markup = re.sub(r'<script type="text/plain" id="plotly-js".*?</script>', "", page,
                        flags=re.S)                  # plotly.js's own strings have links
        assert len(markup) < len(page) - 1_000_000 and 'id="plotly-js"' not in markup
        assert not re.search(r"(?:src|href)=\"https?:", markup)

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
                        rng.integers(0, 256, (100_000, 3)), plotlyjs.plotly_bundle())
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
                        plotlyjs.plotly_bundle())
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
        assert "not a readable cameras.json" in page and 'id="plotly-js"' not in page
        assert '<tr class="failed">' in page and "image a.jpg is corrupt" in page
        assert "<a " not in page                         # nothing to link to

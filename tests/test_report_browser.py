"""report.html of a run and of a batch, opened in headless Chromium (tests/browser.py): offline
(no request but file: and data:), no console error, the 3-D view drawn (three.js, viewer.js) and
answering the mouse, the legend and a resize, one table row per pair, every image decoded and
every link a file.  With TWOVIEW_SCREENSHOTS=docs the README's
screenshots are written there."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from browser import (RENDER_TIMEOUT_MS, broken_images, distinct_colours, drawn_fraction,
                     missing_links, open_page, pixels, save_screenshot, start)
from conftest import write_small_views
from twoview_cli.cli.main import cli
from twoview_cli.export import ply_bytes
from twoview_cli.ground_truth import load_ground_truth
from twoview_cli.report import threejs
from twoview_cli.report.model import read_ply

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"


#: The first scene's viewer state (viewer.js: el.view3d) and its point count.
VIEW = "document.querySelector('.scene').view3d"
POINT_COUNT = f"{VIEW}.points.geometry.getAttribute('position').count"


def canvas_shot(page) -> bytes:
    """The first scene's WebGL canvas alone (not the legend over it), as PNG: drawn again and
    read back in the same task (the drawing buffer is not kept after a frame)."""
    import base64
    url = page.evaluate(f"(() => {{ const v = {VIEW}; v.renderer.render(v.scene, v.camera); "
                        "return v.renderer.domElement.toDataURL('image/png'); })()")
    return base64.b64decode(url.split(",", 1)[1])


def dots_fraction(page) -> float:
    """The fraction of the canvas the points' square dots would cover without overlap: a
    lower bound for what is drawn, halved (dots overlap; a few fall outside the view)."""
    return page.evaluate(f"(() => {{ const v = {VIEW}, c = v.renderer.domElement; "
                         "const n = v.points.geometry.getAttribute('position').count; "
                         "return 0.5 * n * v.points.material.size ** 2 / (c.width * c.height); })()")


def invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def browser():
    pw, b = start()
    yield b
    b.close()
    pw.stop()


@pytest.fixture(scope="module")
def run_page(browser, bundled_run):
    """The default run on 0004-0005 (conftest.bundled_run), its report.html opened."""
    r, out = bundled_run
    assert r.exit_code == 0, r.output
    loaded = open_page(browser, out / "report.html", wait_scenes=True)
    yield out, loaded
    loaded.page.close()


def add_reconstruction(folder: Path) -> int:
    """folder/reconstruction/: the ground-truth cameras of the three views and the 0004-0005
    cloud in the world frame (x_world = R4^T (s x1 - t4), s the true baseline).  -> points."""
    gt = load_ground_truth(SAMPLES / "cameras.json")
    (_, R4, t4), (_, R5, t5) = gt["0004.jpg"], gt["0005.jpg"]
    s = np.linalg.norm(R5.T @ t5 - R4.T @ t4)
    pts, cols = read_ply(folder / "0004__0005" / "points.ply")
    pts, cols = pts[:-2], cols[:-2]                 # the last two vertices: camera centres
    world = (s * pts - t4) @ R4
    rec = folder / "reconstruction"
    rec.mkdir()
    cams = [{"image": n, "K": gt[n][0].tolist(), "R": gt[n][1].tolist(), "t": gt[n][2].tolist()}
            for n in ("0004.jpg", "0005.jpg", "0006.jpg")]
    (rec / "cameras.json").write_text(json.dumps({"cameras": cams}))
    (rec / "points.ply").write_bytes(ply_bytes(world, cols))
    return len(world)


@pytest.fixture(scope="module")
def batch_page(browser, tmp_path_factory):
    """The three bundled views (half size) and a corrupt fourth (a failed pair in place); then a
    reconstruction is added and the batch resumed, so the page has the model."""
    base = tmp_path_factory.mktemp("html-batch")
    views = write_small_views(base / "fountain")            # at half size, calib.yaml beside
    (views / "0007.jpg").write_bytes((SAMPLES / "0006.jpg").read_bytes()[:5000])
    out = base / "out"
    args = ["batch", views, "--calib", CALIB, "--out", out, "-q", "--ground-truth",
            SAMPLES / "cameras.json"]
    r = invoke(args)
    assert r.exit_code == 4, r.output              # one pair failed, the others done
    n_points = add_reconstruction(out / "fountain")
    r = invoke([*args, "--resume"])
    assert r.exit_code == 4, r.output
    loaded = open_page(browser, out / "report.html", wait_scenes=True)
    yield out, loaded, n_points
    loaded.page.close()


def offline_and_clean(loaded):
    assert loaded.errors == []
    assert loaded.requests and all(u.startswith(("file:", "data:")) for u in loaded.requests), \
        loaded.requests


class TestRunPage:
    def test_offline_without_console_errors(self, run_page):
        offline_and_clean(run_page[1])

    def test_scene_draws_the_points_cameras_and_baseline(self, run_page):
        out, loaded = run_page
        page = loaded.page
        rep = json.loads((out / "report.json").read_text())
        names = page.evaluate(f"{VIEW}.layers.map(l => l.name)")
        assert len(names) == 4 and names[1:] == ["camera 1: 0004.jpg", "camera 2: 0005.jpg",
                                                 "baseline"]
        # the base64 arrays decoded to every exported point (the PLY less its two centres)
        assert page.evaluate(POINT_COUNT) == rep["point_cloud"]["points"]
        shot = canvas_shot(page)
        assert drawn_fraction(shot) > dots_fraction(page) > 0 and distinct_colours(shot) > 20
        save_screenshot(page, "report-run.png")
        save_screenshot(page, "report-run-3d.png", ".scene")

    def test_3d_view_runs_after_the_load_event(self, run_page):
        """three.js is inert text until the page has loaded and painted (viewer.js): the load
        event comes before the 3-D view starts, three.js runs once and is the vendored one."""
        page = run_page[1].page
        load, marks = page.evaluate(
            "[performance.getEntriesByType('navigation')[0].loadEventEnd, ['twoview-start', "
            "'twoview-library', 'twoview-rendered'].map(n => performance.getEntriesByName(n)"
            ".map(e => e.startTime))]")
        assert [len(m) for m in marks] == [1, 1, 1]
        assert 0 < load <= marks[0][0] <= marks[1][0] <= marks[2][0]
        assert page.evaluate("document.getElementById('three-js').type") == "text/plain"
        assert page.evaluate("THREE.REVISION") == threejs.REVISION

    def test_drag_rotates_and_double_click_returns(self, run_page):
        """A drag across the canvas turns the view (the picture changes); a double-click puts
        the camera back where it started (the same picture, drawn again)."""
        page = run_page[1].page
        first = pixels(canvas_shot(page))
        canvas = page.locator(".scene canvas").first
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 150, y + 40, steps=5)
        page.mouse.up()
        turned = pixels(canvas_shot(page))
        page.mouse.dblclick(x, y)
        back = pixels(canvas_shot(page))
        assert np.mean(np.any(turned != first, axis=2)) > 0.005
        assert np.array_equal(back, first)

    def test_legend_hides_a_layer(self, run_page):
        """Unticking the points leaves only the cameras and the baseline: far fewer pixels."""
        page = run_page[1].page
        before = drawn_fraction(canvas_shot(page))
        tick = page.locator(".scene .legend input").first
        tick.uncheck()
        hidden = drawn_fraction(canvas_shot(page))
        tick.check()
        assert page.evaluate(f"{VIEW}.points.visible") is True
        assert 0 < hidden < before / 2 and drawn_fraction(canvas_shot(page)) == before

    def test_canvas_follows_a_resize(self, run_page):
        page = run_page[1].page
        size = "[...document.querySelectorAll('.scene canvas')].map(c => c.clientWidth)[0]"
        wide = page.evaluate(size)
        page.set_viewport_size({"width": 800, "height": 900})
        page.wait_for_function(f"{size} < {wide}", timeout=RENDER_TIMEOUT_MS)
        narrow = page.evaluate(f"[{size}, document.querySelector('.scene').clientWidth]")
        page.set_viewport_size({"width": 1280, "height": 900})
        page.wait_for_function(f"{size} === {wide}", timeout=RENDER_TIMEOUT_MS)
        assert narrow[0] == narrow[1] and drawn_fraction(canvas_shot(page)) > dots_fraction(page)

    def test_images_and_links_resolve(self, run_page):
        from PIL import Image
        out, loaded = run_page
        page = loaded.page
        assert broken_images(page) == [] and missing_links(page, out) == []
        width = page.evaluate("document.querySelector('img.flow').naturalWidth")
        assert width == Image.open(out / "flow.png").width


class TestBatchPage:
    def test_offline_without_console_errors(self, batch_page):
        offline_and_clean(batch_page[1])

    def test_one_row_per_pair_failed_in_place(self, batch_page):
        out, loaded, _ = batch_page
        rows = json.loads((out / "summary.json").read_text())["rows"]
        pairs = [r for r in rows if r.get("image1")]
        got = loaded.page.evaluate("[...document.querySelectorAll('#pairs tbody tr')]"
                                   ".map(r => [r.className, r.cells[3].textContent, r.innerText])")
        assert [g[1] for g in got] == [p["image2"] for p in pairs]
        assert [g[0] for g in got] == [p["status"] for p in pairs]
        failed = [g for g in got if g[0] == "failed"]
        assert len(failed) == 1 and "truncated or corrupt" in failed[0][2]

    def test_sorting_by_a_column(self, batch_page):
        page = batch_page[1].page
        col = "rotation (deg)"
        page.locator("#pairs th", has_text=col).click()
        idx = page.evaluate(f"[...document.querySelectorAll('#pairs th')].findIndex(h => "
                            f"h.textContent === {json.dumps(col)})")
        vals = page.evaluate(f"[...document.querySelectorAll('#pairs tbody tr')].map(r => "
                             f"r.cells[{idx}].dataset.v ?? null)")
        nums = [float(v) for v in vals if v is not None]
        assert nums == sorted(nums) and len(nums) == 2 and vals[-1] is None   # blank last
        page.locator("#pairs th", has_text=col).click()
        vals = page.evaluate(f"[...document.querySelectorAll('#pairs tbody tr')].map(r => "
                             f"r.cells[{idx}].dataset.v ?? null)")
        assert [float(v) for v in vals if v is not None] == sorted(nums, reverse=True)

    def test_thumbnails_link_to_each_pair_report(self, batch_page):
        out, loaded, _ = batch_page
        page = loaded.page
        assert broken_images(page) == [] and missing_links(page, out) == []
        links = page.evaluate("[...document.querySelectorAll('#pairs a')].map(a => "
                              "[a.getAttribute('href'), a.querySelector('img').naturalWidth])")
        assert sorted(h for h, _ in links) == ["fountain/0004__0005/report.html",
                                               "fountain/0005__0006/report.html"]
        assert all(w > 0 for _, w in links)

    def test_model_in_3d(self, batch_page):
        out, loaded, n_points = batch_page
        page = loaded.page
        names = page.evaluate(f"{VIEW}.layers.map(l => l.name)")
        assert names[1:] == ["0004.jpg", "0005.jpg", "0006.jpg", "camera path"]
        assert page.evaluate(POINT_COUNT) == n_points
        shot = canvas_shot(page)
        assert drawn_fraction(shot) > dots_fraction(page) > 0 and distinct_colours(shot) > 20
        save_screenshot(page, "report-batch.png")
        save_screenshot(page, "report-batch-3d.png", ".scene")

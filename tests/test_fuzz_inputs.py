"""Fuzz: malformed calibration files and broken or odd images, each through ``twoview run``.

Every case is generated from one seed (no hand-made files): the bundled fountain-P11
calibration written as OpenCV YAML, XML and JSON and then truncated, byte-flipped, stripped
of keys, renamed and filled with NaN, infinities, zeros, negative values, wrong shapes and
wrong types; and the bundled images reduced to 384x256, then truncated, replaced by random
bytes, emptied, shrunk, re-encoded as 16-bit, RGBA, grey, palette, or given a header that
declares a decompression bomb.  Each run must exit with a documented code (0, 2, 3), print
no traceback, put every stderr line under ``twoview:`` with exactly one error line on exit 2,
and leave no output file behind when it fails.
"""

import numpy as np
import pytest
from click.testing import CliRunner

from fuzz_cases import CALIB, CALIB_CASES, IMAGE_CASES, SAMPLES, SEED, SIZE, jpeg_bomb
from twoview_cli.cli.main import cli

FAST = ["--no-crosscheck", "--grid", "12x8"]


def check_run(r, out, expect="any"):
    """The invariants of every run; -> the error line (or '')."""
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "Traceback" not in r.output
    assert r.exit_code in (0, 2, 3), r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert all(ln.startswith("twoview: ") for ln in lines), r.stderr
    errors = [ln for ln in lines if ln.startswith("twoview: error: ")]
    if expect == "bad":
        assert r.exit_code == 2, r.output
    if expect == "ok":
        assert r.exit_code in (0, 3), r.output
    files = sorted(p.name for p in out.iterdir()) if out.exists() else []
    if r.exit_code == 2:
        assert len(errors) == 1, r.stderr
        assert files == [], files
    elif r.exit_code == 3:
        assert len(errors) <= 1 and (files == [] or "report.json" in files), (r.stderr, files)
    else:
        assert errors == [] and "report.json" in files, (r.stderr, files)
    return errors[0] if errors else ""


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """fountain-P11 views 0004 and 0005 reduced to 384x256 (a uniform resize of CALIB's size)."""
    import cv2
    d = tmp_path_factory.mktemp("small")
    paths = []
    for name in ("0004", "0005"):
        img = cv2.resize(cv2.imread(str(SAMPLES / f"{name}.jpg")), SIZE, interpolation=cv2.INTER_AREA)
        p = d / f"{name}.png"
        cv2.imwrite(str(p), img)
        paths.append(p)
    return paths


def run_cli(args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.mark.parametrize("case", CALIB_CASES, ids=[c.id for c in CALIB_CASES])
def test_calibration_file(case, tmp_path, small):
    p = tmp_path / f"cam{case.suffix}"
    p.write_bytes(case.data)
    out = tmp_path / "out"
    r = run_cli(["run", *small, "--calib", p, "--out", out, *FAST])
    err = check_run(r, out, case.expect)
    if r.exit_code == 2 and "resize" not in case.message:
        assert str(p) in err, err                   # the line names the file
    if case.message:
        assert case.message in r.stderr, r.stderr


def test_calibration_suite_size():
    assert len(CALIB_CASES) >= 60
    assert len({c.id for c in CALIB_CASES}) == len(CALIB_CASES)


# ---- images -------------------------------------------------------------------------------
@pytest.mark.parametrize("case", IMAGE_CASES, ids=[c[0] for c in IMAGE_CASES])
def test_image(case, tmp_path, small):
    import cv2
    id, suffix, make, expect = case
    rng = np.random.default_rng([SEED, len(id)])
    position = int(rng.integers(2))                  # the broken image is image 1 or image 2
    bgr = cv2.imread(str(small[position]))
    p = tmp_path / f"img{suffix}"
    make(bgr, rng, p)
    images = list(small)
    images[position] = p
    out = tmp_path / "out"
    r = run_cli(["run", *images, "--calib", CALIB, "--out", out, *FAST])
    err = check_run(r, out, expect)
    if r.exit_code == 2:
        assert str(p) in err, err


def testjpeg_bomb_refused_before_decoding(tmp_path, small, monkeypatch):
    from PIL import ImageFile
    src = tmp_path / "small.jpg"
    import cv2
    cv2.imwrite(str(src), cv2.imread(str(small[0])))
    bomb = tmp_path / "bomb.jpg"
    jpeg_bomb(bomb, src)

    def no_decoding(self):
        raise AssertionError("decoded")
    monkeypatch.setattr(ImageFile.ImageFile, "load", no_decoding)
    out = tmp_path / "out"
    r = run_cli(["run", bomb, small[1], "--calib", CALIB, "--out", out, *FAST])
    assert "3600.0 MP" in check_run(r, out, "bad")
    # under the raised limit it is decoded (both images the bomb: a small second image would be
    # refused first, reduced below the flow's minimum size by the bomb's factor)
    r = run_cli(["run", bomb, bomb, "--calib", CALIB, "--out", out, "--max-pixels", str(10 ** 10), *FAST])
    assert r.exit_code == 2 and "(decoded)" in r.output


def test_image_suite_size():
    assert len(IMAGE_CASES) >= 15

"""Bugs are bugs: only input errors (TwoviewError, OpenCV's errors, OSError) become a failed
pair or a calibration error; anything else propagates (exit 1, traceback under --debug)."""

import shutil
from pathlib import Path

import cv2
import pytest
from click.testing import CliRunner

from twoview_cli import pipeline
from twoview_cli.calibration import files, read_calibration, write_calibration
from twoview_cli.cli.main import cli
from twoview_cli.errors import CalibrationError

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"


def _bug(*args, **kwargs):
    raise ZeroDivisionError("a bug in twoview")


@pytest.fixture
def seq(tmp_path):
    d = tmp_path / "seq"
    d.mkdir()
    for name in ("0004.jpg", "0005.jpg"):
        shutil.copy(SAMPLES / name, d / name)
    return d


def batch(seq, out, *pre):
    return CliRunner().invoke(cli, [*pre, "batch", str(seq), "--calib", str(CALIB), "--out",
                                    str(out), "-q", "--no-crosscheck"])


class TestBatchBugs:
    def test_a_bug_exits_1_with_one_line(self, seq, tmp_path, monkeypatch):
        monkeypatch.setattr(pipeline, "run_pair", _bug)
        r = batch(seq, tmp_path / "out")
        assert r.exit_code == 1, r.output
        lines = [ln for ln in r.output.splitlines() if ln.startswith("twoview:")]
        assert len(lines) == 1 and "internal error: ZeroDivisionError: a bug in twoview" in lines[0]
        assert "Traceback" not in r.output
        assert not (tmp_path / "out" / "summary.csv").exists()

    def test_debug_shows_the_traceback(self, seq, tmp_path, monkeypatch):
        monkeypatch.setattr(pipeline, "run_pair", _bug)
        r = batch(seq, tmp_path / "out", "--debug")
        assert r.exit_code == 1 and isinstance(r.exception, ZeroDivisionError)

    def test_an_opencv_error_is_a_failed_pair(self, seq, tmp_path, monkeypatch):
        def cv_fails(*args, **kwargs):
            raise cv2.error("OpenCV(5.1) error: (-215:Assertion failed) !empty()")
        monkeypatch.setattr(pipeline, "run_pair", cv_fails)
        r = batch(seq, tmp_path / "out")
        assert r.exit_code == 4 and "Assertion failed" in r.output, r.output


class TestBatchImageSizes:
    def test_two_sizes_get_batchs_remedy(self, seq, tmp_path):
        img = cv2.imread(str(seq / "0005.jpg"))
        (seq / "0005.jpg").unlink()
        cv2.imwrite(str(seq / "0005.png"), cv2.resize(img, (768, 512), interpolation=cv2.INTER_AREA))
        r = batch(seq, tmp_path / "out")
        assert r.exit_code == 4, r.output
        assert "calib.yaml" in r.output and "--calib2" not in r.output
        assert "1536x1024" in r.output and "768x512" in r.output


class TestCalibrationFilesBugs:
    def test_a_bug_while_reading_propagates(self, monkeypatch):
        monkeypatch.setattr(files, "_node", _bug)
        with pytest.raises(ZeroDivisionError):
            read_calibration(CALIB)

    def test_a_bug_while_writing_propagates(self, tmp_path, monkeypatch):
        cal = read_calibration(CALIB)
        monkeypatch.setattr(files, "_write_filestorage", _bug)
        with pytest.raises(ZeroDivisionError):
            write_calibration(tmp_path / "c.yaml", cal)
        assert list(tmp_path.iterdir()) == []          # and no file left

    def test_malformed_yaml_is_still_a_calibration_error(self, tmp_path):
        bad = tmp_path / "bad.yaml"
        bad.write_text("%YAML:1.0\ncamera_matrix: [1, 2\n")
        with pytest.raises(CalibrationError, match="not a readable OpenCV FileStorage"):
            read_calibration(bad)

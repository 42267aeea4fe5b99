"""``twoview batch``: planning, the commit protocol, resume, failure isolation, the local pool
and Dask giving the same results, and accuracy against ground truth on fountain-P11."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import write_small_views
from twoview_cli import batch as B
from twoview_cli.calibration import read_calibration
from twoview_cli.cli.main import cli
from twoview_cli.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
CHESS_CALIB = ROOT / "calib" / "chessboard.yaml"
FOUNTAIN = ROOT.parent / "shared" / "data" / "fountain-P11"
# columns that legitimately differ between two runs of the same pairs
VOLATILE = {"time_s", "resumed", "out_dir"}


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def stable(rows):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture
def seq(tmp_path, small_views):
    """A copy of the three bundled views at half size with their calib.yaml (conftest
    small_views): two consecutive pairs."""
    return Path(shutil.copytree(small_views, tmp_path / "seq"))


def batch(seq, out, *extra):
    return run(["batch", seq, "--calib", CALIB, "--out", out, "-q", "--no-crosscheck", *extra])


@pytest.fixture
def reference(batch_reference):
    """(seq, out): the one --jobs 1 run over the bundled views (conftest.batch_reference),
    shared by the comparisons."""
    return batch_reference[:2]


class TestPlanBatch:
    def make(self, tmp_path, names):
        d = tmp_path / "s"
        d.mkdir(exist_ok=True)
        for n in names:
            (d / n).write_bytes(b"x")
        return d

    def test_natural_order(self, tmp_path):
        d = self.make(tmp_path, ["img10.jpg", "img2.jpg", "img1.png", "notes.txt", ".hidden.jpg"])
        assert [p.name for p in B.list_images(d)] == ["img1.png", "img2.jpg", "img10.jpg"]

    @pytest.mark.parametrize("spec, expected", [
        ("consecutive", [(0, 1), (1, 2), (2, 3)]),
        ("step=2", [(0, 2), (1, 3)]),
        ("all", [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]),
        ("window=2", [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)]),
        ("window=9", [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]),
    ])
    def test_pairs(self, spec, expected):
        assert B.pair_indices(4, spec) == expected

    @pytest.mark.parametrize("spec", ["step=0", "every", "step=x", "window=0", "window=-1"])
    def test_bad_pairs_spec(self, spec):
        with pytest.raises(InputError):
            B.parse_pairs(spec)

    def test_jobs_and_folder_calibration(self, tmp_path):
        d = self.make(tmp_path, ["a1.jpg", "a2.jpg", "a3.jpg"])
        jobs = B.plan_batch([d], CALIB, tmp_path / "out")
        assert [j.out_dir for j in jobs] == [tmp_path / "out" / "s" / "a1__a2", tmp_path / "out" / "s" / "a2__a3"]
        assert jobs[0].calib.width == 1536
        cal = read_calibration(CHESS_CALIB)
        shutil.copy(CHESS_CALIB, d / "calib.yaml")
        jobs = B.plan_batch([d], CALIB, tmp_path / "out")
        assert np.allclose(jobs[0].calib.K, cal.K)

    def test_usage_errors(self, tmp_path):
        d = self.make(tmp_path, ["a1.jpg"])
        with pytest.raises(InputError, match="at least two"):
            B.plan_batch([d], CALIB, tmp_path / "out")
        with pytest.raises(InputError, match="not a folder"):
            B.plan_batch([tmp_path / "missing"], CALIB, tmp_path / "out")
        (d / "a2.jpg").write_bytes(b"x")
        with pytest.raises(InputError, match="no calib.yaml"):
            B.plan_batch([d], None, tmp_path / "out")
        with pytest.raises(InputError, match="same name"):
            B.plan_batch([d, d], CALIB, tmp_path / "out")
        (d / "a2.png").write_bytes(b"x")
        with pytest.raises(InputError, match="same name stem"):
            B.plan_batch([d], CALIB, tmp_path / "out")


class TestCommitPair:
    def test_failure_leaves_nothing(self, tmp_path):
        out = tmp_path / "f" / "a__b"

        def write(stage):
            (stage / "report.json").write_text("{}")
            raise OSError("disk full")

        with pytest.raises(OSError):
            B.commit_pair(out, write)
        assert not out.exists() and list(out.parent.iterdir()) == []

    def test_replaces_old_result(self, tmp_path):
        out = tmp_path / "f" / "a__b"
        B.commit_pair(out, lambda s: (s / "x").write_text("old"))
        B.commit_pair(out, lambda s: (s / "x").write_text("new"))
        assert (out / "x").read_text() == "new"
        assert [p.name for p in out.parent.iterdir()] == ["a__b"]


class TestSummarize:
    def test_within_std_counts(self):
        rows = [B.PairSummary(folder="f", image1=f"{k}.jpg", image2=f"{k + 1}.jpg",
                              status="degenerate" if k == 3 else "ok", out_dir="o",
                              rotation_error_deg=e, rotation_std_deg=s)
                for k, (e, s) in enumerate([(0.5, 1.0), (1.5, 1.0), (2.5, 1.0), (3.5, 1.0)])]
        st = B.summarize(rows)
        assert (st["ok"], st["degenerate"], st["failed"]) == (3, 1, 0)
        g = st["ground_truth"]["rotation"]
        assert g["within_std"] == {"1": 1, "2": 2, "3": 3}
        assert g["median_error_deg"] == 2.0 and g["mean_error_deg"] == 2.0
        assert "translation" not in st["ground_truth"]


def reference_copy(reference, tmp_path):
    """(seq, out): the reference run's views and a copy of its output folder (a finished
    --jobs 1 run over them), for the tests that change a finished run."""
    seq, out = reference
    shutil.copytree(out, tmp_path / "out", copy_function=shutil.copy2)
    return seq, tmp_path / "out"


class TestCrashedWorker:
    def test_a_pair_whose_worker_died_twice_is_a_failed_row(self, tmp_path):
        from twoview_cli.batch.execute import crashed_summary
        job = B.PairJob("seq", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", None, tmp_path / "seq" / "0004__0005")
        s = crashed_summary(job)
        assert s.status == "failed" and "died twice" in s.error and "--resume" in s.error
        assert "earlier result" not in s.error
        job.out_dir.mkdir(parents=True)
        assert "earlier result" in crashed_summary(job).error


class TestBatchCommand:
    def test_outputs_and_summary(self, reference):
        seq, out = reference
        pairs = sorted(p.name for p in (out / "seq").iterdir())
        assert pairs == ["0004__0005", "0005__0006"]
        for p in pairs:
            assert {f.name for f in (out / "seq" / p).iterdir()} == {
                "report.json", "points.ply", "flow.png", "report.html", B.MARKER}
            rep = json.loads((out / "seq" / p / "report.json").read_text())
            assert rep["outputs"]["report"] == str(out / "seq" / p / "report.json")
        rows = read_csv(out / "summary.csv")
        assert list(rows[0]) == B.COLUMNS + B.CLOSURE_COLUMNS
        assert [r["status"] for r in rows] == ["ok", "ok"]
        assert all(float(r["rotation_angle_deg"]) > 5 and float(r["rotation_std_deg"]) > 0 for r in rows)
        js = json.loads((out / "summary.json").read_text())
        assert js["schema"] == "twoview.batch/1" and js["stats"]["ok"] == 2
        assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / "report.html").read_text().count("<tr class=") == 2   # one row per pair

    def test_same_as_run(self, reference, tmp_path):
        """batch and run share one code path: the same pair gives the same motion."""
        seq, out = reference
        r = run(["run", seq / "0004.jpg", seq / "0005.jpg", "--calib", seq / "calib.yaml", "--no-crosscheck",
                 "--out", tmp_path / "run", "--json"])
        rep = json.loads(r.output)
        brep = json.loads((out / "seq" / "0004__0005" / "report.json").read_text())
        assert rep["motion"] == brep["motion"]

    def test_refuses_existing_without_resume_or_overwrite(self, reference):
        seq, out = reference
        r = batch(seq, out)
        assert r.exit_code == 2 and "--resume" in r.output

    def test_resume_redoes_exactly_the_deleted_pair(self, reference, tmp_path):
        seq, out = reference_copy(reference, tmp_path)
        kept = (out / "seq" / "0005__0006" / "report.json").stat().st_mtime_ns
        shutil.rmtree(out / "seq" / "0004__0005")
        (out / "seq" / ".0004__0005.partial-dead").mkdir()     # left by a killed run
        r = batch(seq, out, "--resume")
        assert r.exit_code == 0, r.output
        rows = read_csv(out / "summary.csv")
        assert [r["resumed"] for r in rows] == ["false", "true"]
        assert (out / "seq" / "0004__0005" / B.MARKER).is_file()
        assert (out / "seq" / "0005__0006" / "report.json").stat().st_mtime_ns == kept
        assert not (out / "seq" / ".0004__0005.partial-dead").exists()

    def test_resume_redoes_pairs_made_with_other_options(self, reference, tmp_path):
        seq, out = reference_copy(reference, tmp_path)
        r = batch(seq, out, "--resume", "--grid", "30x20")
        assert r.exit_code == 0
        rows = read_csv(out / "summary.csv")
        assert [r["resumed"] for r in rows] == ["false", "false"]
        assert all(int(r["used"]) <= 600 for r in rows)

    def test_overwrite(self, reference, tmp_path):
        seq, out = reference_copy(reference, tmp_path)
        r = batch(seq, out, "--overwrite")
        assert r.exit_code == 0 and "0 from an earlier run" in r.output

    def test_corrupt_image_is_one_failed_row(self, reference, tmp_path):
        """A corrupt fourth view joins a finished run (resumed: the good pairs are not redone)."""
        _, out = reference_copy(reference, tmp_path)
        seq = tmp_path / "seq"
        shutil.copytree(reference[0], seq)
        (seq / "0099.jpg").write_bytes(b"\xff\xd8 not a jpeg")
        r = batch(seq, out, "--resume")
        assert r.exit_code == 4, r.output
        rows = read_csv(out / "summary.csv")
        assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
        assert "cannot be decoded" in rows[2]["error"]
        assert not (out / "seq" / "0006__0099").exists()

    def test_jobs_2_equals_jobs_1(self, reference, tmp_path):
        seq, out = reference
        r = batch(seq, tmp_path / "out", "--jobs", "2")
        assert r.exit_code == 0, r.output
        assert stable(read_csv(tmp_path / "out" / "summary.csv")) == stable(read_csv(out / "summary.csv"))

    def test_dask_local_cluster_equals_local(self, reference, tmp_path):
        seq, out = reference
        r = batch(seq, tmp_path / "out", "--scheduler", "local", "--jobs", "2")
        assert r.exit_code == 0, r.output
        assert stable(read_csv(tmp_path / "out" / "summary.csv")) == stable(read_csv(out / "summary.csv"))

    def test_killed_run_leaves_no_incomplete_pair(self, tmp_path):
        """SIGKILL part-way: every folder under a pair's name is complete; --resume finishes."""
        import os
        import signal
        import subprocess
        import sys
        import time
        # 3 pairs from the three views, renamed into a longer sequence
        seq = write_small_views(tmp_path / "seq", {f"f{k}.jpg": f"000{4 + k % 3}.jpg" for k in range(4)})
        out = tmp_path / "out"
        exe = Path(sys.executable).with_name("twoview")
        p = subprocess.Popen([exe, "batch", seq, "--calib", CALIB, "--out", out, "-q", "--no-crosscheck"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 60
        while time.time() < deadline and not any((out / "seq").glob("f*__f*")):
            time.sleep(0.05)
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        done = sorted((out / "seq").glob("f*__f*"))
        assert 1 <= len(done) < 3
        for d in done:
            assert {f.name for f in d.iterdir()} == {"report.json", "points.ply", "flow.png",
                                                     "report.html", B.MARKER}
        r = batch(seq, out, "--resume")
        assert r.exit_code == 0, r.output
        rows = read_csv(out / "summary.csv")
        assert [r["status"] for r in rows] == ["ok"] * 3
        assert sum(r["resumed"] == "true" for r in rows) == len(done)
        assert not [p for p in (out / "seq").iterdir() if p.name.startswith(".")]

    def test_progress_on_stderr_unless_quiet(self, batch_reference, tmp_path):
        seq, _, quiet = batch_reference                 # the same run with -q
        loud = run(["batch", seq, "--calib", CALIB, "--out", tmp_path / "a", "--no-crosscheck"])
        assert "pairs" in loud.stderr and quiet.stderr == ""
        assert "2 pairs: 2 ok" in loud.stdout and "2 pairs: 2 ok" in quiet.stdout

    def test_unwritable_out_is_a_usage_error(self, seq, tmp_path):
        (tmp_path / "file").write_text("x")
        r = batch(seq, tmp_path / "file" / "out")
        assert r.exit_code == 2 and "choose a writable --out" in r.output

    @pytest.mark.parametrize("extra", [["--calib2", CALIB], ["--resume", "--overwrite"],
                                       ["--pairs", "step=0"], ["--jobs", "0"]])
    def test_usage_errors_exit_2(self, seq, tmp_path, extra):
        r = batch(seq, tmp_path / "out", *extra)
        assert r.exit_code == 2 and not (tmp_path / "out").exists()


@pytest.mark.skipif(not (FOUNTAIN / "cameras.json").is_file(),
                    reason=f"fountain-P11 ground truth not found at {FOUNTAIN}")
class TestFountainGroundTruth:
    def test_ten_consecutive_pairs(self, tmp_path):
        r = run(["batch", FOUNTAIN / "images", "--calib", CALIB, "--out", tmp_path, "-q",
                 "--ground-truth", FOUNTAIN / "cameras.json"])      # in this process: no workers to start
        assert r.exit_code == 0, r.output
        st = json.loads((tmp_path / "summary.json").read_text())["stats"]
        assert st["ok"] == 10
        g = st["ground_truth"]
        assert g["rotation"]["evaluated"] == 10 and g["translation"]["evaluated"] == 10
        assert g["rotation"]["median_error_deg"] < 0.05
        assert g["translation"]["median_error_deg"] < 0.2

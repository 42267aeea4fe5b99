"""``twoview batch`` reliability: the lock on OUT, --overwrite keeping a result whose redo
fails, --resume redoing pairs whose calibration changed, output errors (a file-size limit
standing in for a full disk) stopping with exit 2 and no half-written file, folder modes,
Ctrl-C, option validation; PairSummary and summary.png."""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import write_small_views
from test_batch import CALIB, batch, read_csv, reference, reference_copy, seq  # noqa: F401 (fixtures)

from twoview_cli import batch as B
from twoview_cli.calibration import read_calibration, write_calibration
from twoview_cli.errors import OutputError

TWOVIEW = Path(sys.executable).with_name("twoview")


def umask():
    u = os.umask(0)
    os.umask(u)
    return u


def limited(nbytes):
    """preexec_fn: files of this process may not grow past nbytes (EFBIG, like ENOSPC)."""
    def f():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    return f


def batch_process(seq, out, *extra, **popen):
    cmd = [TWOVIEW, "batch", seq, "--calib", CALIB, "--out", out, "-q", "--no-crosscheck", *extra]
    return subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **popen)


def hidden(folder):
    return [p.name for p in Path(folder).iterdir() if p.name.startswith(".")]


class TestLock:
    def test_live_lock_refuses_with_exit_2(self, seq, tmp_path):
        out = tmp_path / "out"
        with B.batch_lock(out):
            r = batch(seq, out)
        assert r.exit_code == 2 and "in use by another twoview batch" in r.output
        assert f"pid {os.getpid()}" in r.output
        assert not (out / "seq").exists()           # refused before touching any pair

    def test_lock_of_a_killed_process_is_taken_over(self, seq, tmp_path):
        out = tmp_path / "out"
        code = ("import sys, time\nfrom twoview_cli.batch import batch_lock\n"
                "with batch_lock(sys.argv[1]):\n    print('held', flush=True)\n    time.sleep(120)\n")
        holder = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
        try:
            assert holder.stdout.readline().strip() == "held"
            r = batch(seq, out)
            assert r.exit_code == 2 and f"pid {holder.pid} on" in r.output
        finally:
            holder.kill()
            holder.wait()
        assert json.loads((out / B.LOCK_NAME).read_text())["pid"] == holder.pid     # left behind
        r = batch(seq, out)
        assert r.exit_code == 0, r.output


class TestOverwrite:
    def test_failed_redo_keeps_the_earlier_result(self, reference, tmp_path):
        _, out = reference_copy(reference, tmp_path)           # a finished run ...
        seq = tmp_path / "seq"
        shutil.copytree(reference[0], seq)                      # ... and views of our own to break
        before = {p: (out / "seq" / p / "report.json").read_bytes() for p in ("0004__0005", "0005__0006")}
        (seq / "0005.jpg").write_bytes(b"\xff\xd8 not a jpeg")          # both pairs now fail
        r = batch(seq, out, "--overwrite")
        assert r.exit_code == 4, r.output
        rows = read_csv(out / "summary.csv")
        assert [r["status"] for r in rows] == ["failed", "failed"]
        assert all("earlier result" in r["error"] and "is kept" in r["error"] for r in rows)
        for p, data in before.items():
            assert (out / "seq" / p / "report.json").read_bytes() == data
            assert (out / "seq" / p / B.MARKER).is_file()
        assert hidden(out / "seq") == []

    def test_kill_between_the_renames_puts_the_old_result_back(self, tmp_path):
        pair = tmp_path / "seq" / "a__b"
        B.commit_pair(pair, lambda s: [(s / n).write_text(n) for n in ("x", B.MARKER)])
        os.rename(pair, pair.parent / ".a__b.old-0123")     # what a kill there leaves
        (pair.parent / ".c__d.old-4567").mkdir()             # an old copy whose new one is in place
        (pair.parent / "c__d").mkdir()
        B.remove_stale_staging([pair.parent])
        assert (pair / "x").read_text() == "x"
        assert hidden(pair.parent) == []


class TestResumeCalibration:
    def test_changed_calibration_is_redone(self, reference, tmp_path):
        """A finished run (a copy of the shared reference run, over a copy of its views)
        resumes whole; with fx 0.1 % off in the sequence's calib.yaml both pairs are redone,
        and a further --resume takes them."""
        _, out = reference_copy(reference, tmp_path)
        seq = tmp_path / "seq"
        shutil.copytree(reference[0], seq)
        r = batch(seq, out, "--resume")
        assert r.exit_code == 0, r.output
        assert [r["resumed"] for r in read_csv(out / "summary.csv")] == ["true", "true"]
        cal = read_calibration(seq / "calib.yaml")
        K = cal.K.copy()
        K[0, 0] *= 1.001
        write_calibration(seq / "calib.yaml", type(cal)(K=K, dist=cal.dist, width=cal.width,
                                                       height=cal.height))
        r = batch(seq, out, "--resume")
        assert r.exit_code == 0, r.output
        assert [r["resumed"] for r in read_csv(out / "summary.csv")] == ["false", "false"]
        r = batch(seq, out, "--resume")
        assert [r["resumed"] for r in read_csv(out / "summary.csv")] == ["true", "true"]

    def test_hash_sees_every_number(self):
        cal = read_calibration(CALIB)
        h = B.calibration_sha256(cal)
        assert B.calibration_sha256(read_calibration(CALIB)) == h
        d = cal.dist.copy()
        d[0] += 1e-12
        for other in (type(cal)(K=cal.K, dist=d, width=cal.width, height=cal.height),
                      type(cal)(K=cal.K, dist=cal.dist, width=cal.width + 1, height=cal.height)):
            assert B.calibration_sha256(other) != h


class TestOutputErrors:
    def test_full_disk_stops_with_exit_2_and_no_half_pair(self, seq, tmp_path):
        out = tmp_path / "out"
        p = batch_process(seq, out, preexec_fn=limited(4096))
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 2, stderr
        lines = [ln for ln in stderr.splitlines() if ln.startswith("twoview:")]
        assert len(lines) == 1 and "rerun with --resume" in lines[0] and "Traceback" not in stderr
        assert list((out / "seq").iterdir()) == []      # no pair folder, no staging folder
        assert not (out / "summary.csv").exists()

    def test_full_disk_at_the_start_leaves_no_empty_lock(self, seq, tmp_path):
        out = tmp_path / "out"
        p = batch_process(seq, out, preexec_fn=limited(0))      # not one byte can be written
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 2 and "cannot write" in stderr, stderr
        assert not (out / B.LOCK_NAME).exists()
        assert batch(seq, out).exit_code == 0                   # and the next batch runs

    def test_failed_write_keeps_the_earlier_holders_line(self, tmp_path, monkeypatch):
        from twoview_cli.batch import lock
        with B.batch_lock(tmp_path):
            pass
        before = (tmp_path / B.LOCK_NAME).read_bytes()

        def full(fd, data, offset):
            raise OSError(28, "No space left on device")
        monkeypatch.setattr(lock.os, "pwrite", full)
        with pytest.raises(OutputError, match="No space"):
            with B.batch_lock(tmp_path):
                pass
        assert (tmp_path / B.LOCK_NAME).read_bytes() == before

    def test_summary_files_are_written_as_one_set(self, reference, tmp_path):
        seq, out = reference_copy(reference, tmp_path)         # a finished run
        names = ("summary.csv", "summary.json", "summary.png")
        before = {n: (out / n).read_bytes() for n in names}
        limit = len(before["summary.csv"]) + 256      # the new csv fits, json and png do not
        assert len(before["summary.json"]) > limit
        p = batch_process(seq, out, "--resume", preexec_fn=limited(limit))
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 2 and stderr.startswith("twoview: error: cannot write"), stderr
        assert {n: (out / n).read_bytes() for n in names} == before      # the old set, untouched
        assert hidden(out) == [B.LOCK_NAME]


class TestModesAndSignals:
    def test_pair_folders_have_the_normal_mode(self, reference):
        _, out = reference
        want = 0o777 & ~umask()
        for d in (out / "seq", *(out / "seq").iterdir()):
            assert d.stat().st_mode & 0o777 == want

    def test_commit_uses_the_umask(self, tmp_path):
        old = os.umask(0o027)
        try:
            B.commit_pair(tmp_path / "f" / "a__b", lambda s: None)
        finally:
            os.umask(old)
        assert (tmp_path / "f" / "a__b").stat().st_mode & 0o777 == 0o750

    def test_ctrl_c_exits_130_and_keeps_complete_pairs(self, tmp_path):
        seq = write_small_views(tmp_path / "seq", {f"f{k}.jpg": f"000{4 + k % 3}.jpg" for k in range(6)})
        out = tmp_path / "out"
        # a Ctrl-C reaches it as in a terminal even when this test runs as a background job
        # (a shell starts those with SIGINT ignored, and a child inherits that: twoview, like
        # any program, then leaves it ignored)
        p = batch_process(seq, out, start_new_session=True,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.time() + 60
        while time.time() < deadline and not any((out / "seq").glob("f*__f*")):
            time.sleep(0.05)
        os.killpg(p.pid, signal.SIGINT)            # as a terminal's Ctrl-C: the whole group
        _, stderr = p.communicate(timeout=60)
        assert p.returncode == 130, stderr
        assert "rerun with --resume" in stderr and "Traceback" not in stderr
        done = list((out / "seq").glob("f*__f*"))
        assert 1 <= len(done) < 5 and all((d / B.MARKER).is_file() for d in done)
        assert hidden(out / "seq") == []


@pytest.mark.parametrize("extra, message", [
    (["--jobs", "5000"], "--jobs must be"), (["--threads", "2000"], "--threads must be"),
    (["--pairs", "step=" + "9" * 5000], "digits"), (["--pairs", "step=3"], "gives no pair"),
    (["--scheduler", " "], "--scheduler must be")])
def test_batch_options_one_line_exit_2(seq, tmp_path, extra, message):
    r = batch(seq, tmp_path / "out", *extra)
    assert r.exit_code == 2 and message in r.output and len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


class TestPairSummary:
    def test_from_report_round_trip_and_columns(self, reference):
        _, out = reference
        rep = json.loads((out / "seq" / "0004__0005" / "report.json").read_text())
        s = B.PairSummary.from_report(rep, folder="seq", image1="0004.jpg", image2="0005.jpg",
                                      out_dir="o")
        assert s.status == "ok" and s.R.shape == (3, 3) and s.T.shape == (3,)
        t = B.PairSummary.from_json(json.loads(json.dumps(s.to_json())))
        assert t.columns() == s.columns()
        c = s.columns()
        assert list(c) == B.COLUMNS
        assert [c["rotvec_x"], c["rotvec_y"], c["rotvec_z"]] == rep["motion"]["rotation_vector_rad"]
        assert [c["t_x"], c["t_y"], c["t_z"]] == rep["motion"]["translation_direction"]

    def test_malformed_marker_summary_is_rejected(self):
        with pytest.raises(ValueError):
            B.PairSummary.from_json({"folder": "f", "image1": "a", "image2": "b", "status": "ok",
                                     "out_dir": "o", "R": [[1.0, 0.0], [0.0, 1.0]]})


class TestSummaryFigure:
    def test_markers_legend_outside_full_width_shading(self):
        from twoview_cli.batch.plot import summary_figure
        rng = np.random.default_rng(3)
        rows = [B.PairSummary(folder="f", image1=f"{k}.jpg", image2=f"{k + 1}.jpg", status="ok",
                              out_dir="o", rotation_angle_deg=float(rng.uniform(5, 10)),
                              rotation_std_deg=0.01, translation_std_deg=0.02, image_error_px=0.1)
                for k in range(5)]
        rows[-1] = B.PairSummary.failed(folder="f", image1="4.jpg", image2="5.jpg", out_dir="o", error="x")
        fig = summary_figure(rows)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        for a in fig.axes[:3]:
            assert a.get_xlim() == (-0.5, 4.5)
            spans = [(p.get_x(), p.get_x() + p.get_width()) for p in a.patches]
            assert spans == [(3.5, 4.5)]        # the failed last pair, full width
            assert all(line.get_linestyle() == "None" for line in a.lines if line.get_marker() != "None")
        legend = fig.axes[1].get_legend().get_window_extent(r)
        assert legend.x0 >= max(a.get_window_extent(r).x1 for a in fig.axes[:3])
        labels = fig.axes[2].get_xticklabels()
        assert [t.get_text() for t in labels] == [f"{k}-{k + 1}" for k in range(5)]
        assert min(t.get_fontsize() for t in labels) >= 8


class TestWriteSummary:
    def test_extra_files_join_the_set(self, tmp_path):
        rows = [B.PairSummary.failed(folder="f", image1="a.jpg", image2="b.jpg", out_dir="o", error="x")]
        paths = B.write_summary(tmp_path, rows, B.summarize(rows), {"pairs": "consecutive"},
                                extra={"closure.csv": "triplet,angle_deg\n"})
        assert set(paths) == {"csv", "json", "plot", "closure.csv"}
        assert (tmp_path / "closure.csv").read_text() == "triplet,angle_deg\n"
        js = json.loads(paths["json"].read_text())
        assert js["stats"]["failed"] == 1 and js["rows"][0]["error"] == "x"
        assert hidden(tmp_path) == []

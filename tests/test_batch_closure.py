"""``batch --closure`` on the three bundled views: the pairs (i, i+2) are added, one triplet is
closed, and summary.csv / summary.json / summary.png carry it."""

import json

import numpy as np

from test_batch import batch, read_csv, seq  # noqa: F401 (fixture)

from pathlib import Path

from twoview_cli.batch.closure import triplets
from twoview_cli.batch.plan import PairJob, pair_indices, with_closure_pairs
from twoview_cli.batch.record import PairSummary


class TestClosurePairs:
    def test_adds_pairs_two_apart(self):
        assert with_closure_pairs([(0, 1), (1, 2), (2, 3)], 4) == [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)]

    def test_keeps_other_pairs(self):
        assert (0, 3) in with_closure_pairs([(0, 3)], 4)


class TestTripletsOfPlannedPairs:
    """Which triplets are closed: every a < b < c whose three pairs were planned."""

    @staticmethod
    def planned(n, indices):
        names = [f"v{i}.jpg" for i in range(n)]
        jobs = [PairJob("f", Path(names[i]), Path(names[j]), None, Path(".")) for i, j in indices]
        failed = [PairSummary("f", names[i], names[j], "failed", ".", error="x") for i, j in indices]
        return [(t.image1, t.image2, t.image3) for t in triplets(jobs, failed)]

    def test_closure_pairs_give_the_consecutive_triplets(self):
        got = self.planned(11, with_closure_pairs(pair_indices(11, "consecutive"), 11))
        assert got == [(f"v{i}.jpg", f"v{i + 1}.jpg", f"v{i + 2}.jpg") for i in range(9)]

    def test_window_gives_every_triplet_within_reach(self):
        got = self.planned(11, pair_indices(11, "window=5"))
        idx = [tuple(int(n[1:-4]) for n in t) for t in got]
        expected = [(a, b, c) for a in range(11) for b in range(a + 1, 11) for c in range(b + 1, min(a + 5, 10) + 1)]
        assert idx == expected and len(idx) == 70

    def test_left_out_with_the_reason(self):
        jobs = [PairJob("f", Path(a), Path(b), None, Path(".")) for a, b in (("a", "b"), ("b", "c"), ("a", "c"))]
        (t,) = triplets(jobs, [PairSummary("f", "a", "b", "failed", ".", error="x")])
        assert t.closure is None and t.error == "a-b failed; pair not processed; pair not processed"


class TestBatchClosure:
    def test_triplet_row_and_stats(self, seq, tmp_path):
        out = tmp_path / "out"
        r = batch(seq, out, "--closure")
        assert r.exit_code == 0, r.output
        rows = read_csv(out / "summary.csv")
        pairs = {(x["image1"], x["image2"]) for x in rows if x["status"] == "ok"}
        assert {x["configuration"] for x in rows if x["status"] == "ok"} == {"general"}
        assert pairs == {("0004.jpg", "0005.jpg"), ("0005.jpg", "0006.jpg"), ("0004.jpg", "0006.jpg")}
        (t,) = [x for x in rows if x["status"] == "triplet"]
        assert (t["image1"], t["image2"], t["image3"]) == ("0004.jpg", "0005.jpg", "0006.jpg")
        angle, std, p = float(t["closure_angle_deg"]), float(t["closure_std_deg"]), float(t["closure_p_value"])
        assert 0 <= angle < 1.0 and 0 < std < 0.5 and 0 <= p <= 1
        # sigma_c is the root sum of the three pairs' squared rotation std (independent pairs)
        stds = [float(x["rotation_std_deg"]) for x in rows if x["status"] == "ok"]
        assert np.isclose(std, np.sqrt(np.sum(np.square(stds))), rtol=1e-6)
        stats = json.loads((out / "summary.json").read_text())["stats"]["closure"]
        assert stats["triplets"] == 1 and stats["evaluated"] == 1 and stats["left_out"] == 0
        assert stats["rotation_within_2sigma"] == int(angle <= 2 * std)
        assert len(stats["calibration_curve"]["observed"]) == 1
        assert "closure" in r.output and (out / "summary.png").stat().st_size > 0

    def test_degenerate_or_failed_pairs_are_left_out(self, seq, tmp_path):
        (seq / "0006.jpg").write_bytes(b"not a jpeg")
        out = tmp_path / "out"
        r = batch(seq, out, "--closure")
        assert r.exit_code == 4
        (t,) = [x for x in read_csv(out / "summary.csv") if x["status"].startswith("triplet")]
        assert t["status"] == "triplet-left-out" and "failed" in t["error"]
        stats = json.loads((out / "summary.json").read_text())["stats"]["closure"]
        assert stats["left_out"] == 1 and stats["evaluated"] == 0

"""``batch --closure`` on the three bundled views: the pairs (i, i+2) are added, one triplet is
closed, and summary.csv / summary.json / summary.png carry it."""

import json

import numpy as np

from test_batch import batch, read_csv, seq  # noqa: F401 (fixture)

from twoview_cli.batch.plan import with_closure_pairs


class TestClosurePairs:
    def test_adds_pairs_two_apart(self):
        assert with_closure_pairs([(0, 1), (1, 2), (2, 3)], 4) == [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)]

    def test_keeps_other_pairs(self):
        assert (0, 3) in with_closure_pairs([(0, 3)], 4)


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

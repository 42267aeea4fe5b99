"""overlap.py: the evidence that two images overlap, the refusal (exit 3) of pairs that do not,
and the weak-evidence signals of conditioning.py, through ``twoview run`` (CliRunner)."""

import json
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.cli.main import cli
from twoview_cli.conditioning import ConditioningOptions, assess
from twoview_cli.errors import EstimationError
from twoview_cli.correspondences.mirror import MirrorEvidence
from twoview_cli.overlap import (OverlapEvidence, OverlapOptions, check_not_mirrored,
                                 check_overlap, is_mirrored, overlaps)

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
CHESS = ROOT / "calib" / "chessboard"


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def evidence(sampled, kept, inliers):
    return OverlapEvidence(sampled=sampled, kept=kept, essential_inliers=inliers,
                           guidance="homography", guidance_matches=40, guidance_inliers=20)


class TestOverlapRule:
    def test_fractions(self):
        e = evidence(1200, 300, 240)
        assert e.kept_fraction == pytest.approx(0.25) and e.inlier_fraction == pytest.approx(0.2)
        assert e.inlier_ratio == pytest.approx(0.8)
        d = e.to_dict()
        assert d["inlier_ratio"] == pytest.approx(0.8) and json.dumps(d)

    def test_each_threshold_refuses_on_its_own(self):
        o = OverlapOptions()
        n = 1000
        # enough of the samples, but few of the kept ones fit: noise-like
        assert not overlaps(evidence(n, n, int(0.5 * n)), o)
        # nearly all kept ones fit, but few samples were kept, and fewer than min_weak_inliers
        assert not overlaps(evidence(n, o.min_weak_inliers - 1, o.min_weak_inliers - 1), o)
        assert overlaps(evidence(n, int(0.1 * n), int(0.09 * n)), o)
        assert not evidence(n, int(0.1 * n), int(0.09 * n)).weak
        assert not overlaps(evidence(n, 0, 0), o)

    def test_weak_but_there_is_not_refused(self):
        """Under 5 % of the samples on one motion but min_weak_inliers of them, at 0.8 of the
        kept (the masked fountain 4 views apart): a pose, flagged weak; the same count at a
        noise-like ratio (0.6) is refused."""
        o = OverlapOptions()
        weak = evidence(1000, 36, 29)
        assert overlaps(weak, o) and weak.weak and weak.inlier_fraction < o.min_inlier_fraction
        assert not overlaps(evidence(1000, 50, 30), o)

    def test_refusal_gives_the_evidence(self):
        with pytest.raises(EstimationError, match="may not overlap") as err:
            check_overlap(evidence(1200, 130, 40))
        msg = str(err.value)
        assert "130 of 1200" in msg and "40 SIFT matches" in msg and "\n" not in msg

    def test_bad_thresholds(self):
        with pytest.raises(ValueError):
            OverlapOptions(min_inlier_ratio=1.5)
        with pytest.raises(ValueError):
            OverlapOptions(mirror_ratio=0.5)


class TestMirrorRule:
    def test_both_conditions(self):
        o = OverlapOptions()
        n = 4 * o.min_mirrored_inliers
        direct = int(n / o.mirror_ratio)
        assert is_mirrored(MirrorEvidence(direct - 1, n + 20, n), o)
        assert not is_mirrored(MirrorEvidence(direct + 1, n + 20, n), o)      # direct enough
        few = o.min_mirrored_inliers - 1                                       # too few to count
        assert not is_mirrored(MirrorEvidence(0, few, few), o)
        assert not is_mirrored(None, o)

    def test_a_mirror_is_not_overlapping(self):
        e = evidence(1200, 900, 880)
        assert overlaps(e)
        m = OverlapEvidence(**{**e.__dict__, "mirror": MirrorEvidence(40, 600, 500)})
        assert not overlaps(m)
        with pytest.raises(EstimationError, match="mirror image of image 1") as err:
            check_overlap(m)
        assert "500 of image 1" in str(err.value) and "against 40 direct" in str(err.value)
        check_not_mirrored(MirrorEvidence(400, 600, 500))                       # no raise
        assert m.to_dict()["mirror"] == {"direct_inliers": 40, "mirrored_matches": 600,
                                         "mirrored_inliers": 500}


def _noise(path, seed, shape=(480, 640)):
    cv2.imwrite(str(path), np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8))


class TestRunRefusesNonOverlapping:
    def test_two_noise_images(self, tmp_path):
        _noise(tmp_path / "a.png", 1, (1024, 1536))
        _noise(tmp_path / "b.png", 2, (1024, 1536))
        r = run(["run", tmp_path / "a.png", tmp_path / "b.png", "--calib", CALIB,
                 "--out", tmp_path / "out", "--no-crosscheck"])
        assert r.exit_code == 3, r.output
        assert "may not overlap" in r.output and "forward-backward" in r.output
        assert not (tmp_path / "out" / "report.json").exists()

    def _mirror_refused(self, image, calib, tmp_path):
        """image against its left-right mirror: exit 3, the mirror reason with its counts, no
        report.  -> (mirrored inliers, direct inliers) from the message."""
        import re
        cv2.imwrite(str(tmp_path / "m.png"), cv2.flip(cv2.imread(str(image)), 1))
        r = run(["run", image, tmp_path / "m.png", "--calib", calib, "--out", tmp_path / "out",
                 "--no-crosscheck"])
        assert r.exit_code == 3, r.output
        assert "may not overlap" in r.output and "mirror image of image 1" in r.output
        assert not (tmp_path / "out" / "report.json").exists()
        got = re.search(r"\((\d+) of image 1's SIFT features .* against (\d+) direct", r.output)
        return int(got.group(1)), int(got.group(2))

    def test_an_image_and_its_mirror(self, tmp_path):
        mirrored, direct = self._mirror_refused(SAMPLES / "0004.jpg", CALIB, tmp_path)
        assert mirrored > OverlapOptions().mirror_ratio * direct

    def test_a_chessboard_and_its_mirror(self, tmp_path):
        """A board's mirror image is a board: before the mirror test, left11 against its mirror
        gave exit 0, "well conditioned" (bench/README.md); the mirrored matches give it away."""
        mirrored, direct = self._mirror_refused(CHESS / "left11.jpg",
                                                ROOT / "calib" / "chessboard.yaml", tmp_path)
        assert mirrored > OverlapOptions().mirror_ratio * direct

    def test_a_real_chessboard_pair_is_not_a_mirror(self, tmp_path):
        """Views 11 and 12 of the board: 41 mirrored matches on one homography (the board is
        symmetric) against 77 direct ones; not refused: a report is written (exit 0 today; a
        degenerate verdict, exit 3 with the report, would be another stage's)."""
        r = run(["run", CHESS / "left11.jpg", CHESS / "left12.jpg", "--calib",
                 ROOT / "calib" / "chessboard.yaml", "--out", tmp_path / "out", "--json",
                 "--no-crosscheck"])
        assert r.exit_code in (0, 3) and "mirror image" not in r.output, r.output
        assert (tmp_path / "out" / "report.json").exists()
        m = json.loads((tmp_path / "out" / "report.json").read_text())["overlap"]["mirror"]
        assert not is_mirrored(MirrorEvidence(**m)) and m["direct_inliers"] > m["mirrored_inliers"]

    def test_a_real_pair_reports_its_evidence(self, tmp_path):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                 "--out", tmp_path / "out", "--no-crosscheck", "--json"])
        assert r.exit_code == 0, r.output
        rep = json.loads(r.output)
        ov = rep["overlap"]
        o = OverlapOptions()
        assert ov["inlier_fraction"] >= o.min_inlier_fraction and ov["inlier_ratio"] >= o.min_inlier_ratio
        c = rep["correspondences"]         # the essential inliers, less those trim.py dropped
        assert ov["essential_inliers"] == c["used"] + c["trimmed"]
        m = ov["mirror"]
        assert m["direct_inliers"] > o.mirror_ratio * m["mirrored_inliers"] > 0
        assert m["direct_inliers"] == rep["correspondences"]["guidance"]["fundamental_inliers"]
        cond = rep["conditioning"]
        assert cond["weak"] is False and cond["reasons"] == []
        assert cond["z_R"] < ConditioningOptions().max_disagreement_z
        assert rep["estimated_errors"]["degenerate"] is False


def _est(zR_deg=(0.01, 0.01), std=(0.01, 0.01), flags=(), focal=None):
    """A stand-in estimation.Estimate: linear and refined motions zR_deg[0] apart in rotation
    (about z) with std; the same T; focal: its focal_check.FocalEvidence."""
    from twoview_cli.synthetic import rotation_matrix
    mk = lambda R, fl=(): SimpleNamespace(R=R, T=np.array([1.0, 0, 0]), flags=fl)
    cov = SimpleNamespace(rotation_std_deg=std[0], translation_direction_std_deg=std[1])
    return SimpleNamespace(linear=mk(np.eye(3)), motion=mk(rotation_matrix((0, 0, 1), zR_deg[0]), flags),
                           linear_errors=cov, errors=cov, focal=focal)


class TestConditioning:
    def test_agreeing_estimates_are_clean(self):
        c = assess(_est(zR_deg=(0.01, 0)), inlier_fraction=0.5)
        assert c.z_R == pytest.approx(0.01 / np.hypot(0.01, 0.01)) and not c.weak

    def test_disagreement_beyond_its_sigma(self):
        z = ConditioningOptions().max_disagreement_z
        c = assess(_est(zR_deg=(1.2 * z * np.hypot(0.01, 0.01), 0)), inlier_fraction=0.5)
        assert c.weak and "differ" in c.reasons[0]
        assert not assess(_est(zR_deg=(0.8 * z * np.hypot(0.01, 0.01), 0)), 0.5).weak

    def test_a_contradicted_focal_length(self):
        from twoview_cli.focal_check import FocalEvidence
        z = ConditioningOptions().max_focal_z
        c = assess(_est(focal=FocalEvidence(scale=1.25, z=1.1 * z, focal_px=1100.0)), 0.5)
        assert c.weak and "focal length 1.25 times" in c.reasons[0] and "1375 px" in c.reasons[0]
        assert not assess(_est(focal=FocalEvidence(scale=1.25, z=0.9 * z, focal_px=1100.0)), 0.5).weak
        assert c.to_dict()["focal"] == {"scale": 1.25, "z": 1.1 * z, "focal_px": 1100.0}

    def test_points_behind_and_few_inliers(self):
        assert assess(_est(flags=("negative_depths",)), 0.5).reasons == ("points lie behind a camera",)
        low = ConditioningOptions().min_inlier_fraction * 0.9
        assert "fit one motion" in assess(_est(), low).reasons[0]


class TestWeakEvidenceOnARealPair:
    def test_chessboard_3_4_is_flagged(self, tmp_path):
        """The board moves across a static camera; the flow follows the background and the
        board's edge: the general motion is ~40 degrees off (PnP ground truth, bench/README.md)
        with a sigma of hundredths of a degree.  Its points behind a camera flag it (exit 3):
        as weak evidence, or (ratio in the band) near_planar; or, with spread samples (the
        board on a plain background), it is refused outright: exit 3 and no report."""
        r = run(["run", CHESS / "left03.jpg", CHESS / "left04.jpg", "--calib",
                 ROOT / "calib" / "chessboard.yaml", "--out", tmp_path / "out", "--json",
                 "--no-crosscheck"])
        if "may not overlap" in r.output:
            assert r.exit_code == 3 and not (tmp_path / "out" / "report.json").exists()
            return
        rep = json.loads(r.stdout)
        assert r.exit_code == 3 and rep["estimated_errors"]["degenerate"] is True
        weak = rep["conditioning"] is not None and rep["conditioning"]["weak"]
        assert weak or rep["configuration"]["configuration"] == "near_planar"
        assert any("behind a camera" in w for w in rep["warnings"])

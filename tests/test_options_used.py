"""Options that cannot apply: refused when given explicitly (exit 2, one line), otherwise
recorded in report.json's ``options_used`` as they took effect (options_used.py)."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.cli.main import cli
from twoview_cli.correspondences import Guidance
from twoview_cli.options_used import option_warnings, options_used
from twoview_cli.run_options import RunOptions

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


class TestRefusedCombinations:
    @pytest.mark.parametrize("args, option", [
        (["--flow", "farneback", "--preset", "fast"], "--preset"),
        (["--algorithm", "lt", "--loss", "cauchy"], "--loss"),
        (["--algorithm", "tsai-huang", "--loss", "squared"], "--loss"),
        (["--algorithm", "tsai-huang", "--refine"], "--refine"),
        (["--algorithm", "lt", "--rotation-method", "e"], "--rotation-method"),
        (["--no-refine", "--loss", "cauchy"], "--loss"),
    ])
    def test_exit_2_one_line(self, tmp_path, args, option):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                 "--out", tmp_path / "out", *args])
        assert r.exit_code == 2, r.output
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and option in lines[0] and "no effect" in lines[0]
        assert not (tmp_path / "out").exists()

    def test_batch_refuses_too(self, tmp_path):
        r = run(["batch", SAMPLES, "--calib", CALIB, "--out", tmp_path / "out",
                 "--flow", "farneback", "--preset", "ultrafast"])
        assert r.exit_code == 2 and "--preset" in r.stderr


def _est(general=True, refined=True, structure=True, inflation=1.3):
    cov = np.zeros((5, 2, 2)) if structure else np.zeros((2, 2))
    return SimpleNamespace(linear_determined=general, linear=object() if refined else None,
                           rotation_method="w", calibration_errors=None,
                           noise=SimpleNamespace(cov1_n=cov, inflation=inflation))


class TestOptionsUsed:
    def test_guidance_fallback_is_recorded_and_warned(self):
        g = Guidance(np.eye(3), "scale", 9, 0)
        used = options_used(RunOptions(), _est(), g)
        assert used.guidance == "none" and used.guidance_fallback is True
        w = option_warnings(RunOptions(), used, g)
        assert len(w) == 1 and "fell back to plain flow" in w[0] and "9 SIFT matches" in w[0]

    def test_guidance_used(self):
        used = options_used(RunOptions(), _est(), Guidance(np.eye(3), "homography", 300, 200))
        assert used.guidance == "homography" and not used.guidance_fallback
        assert option_warnings(RunOptions(), used, None) == []

    def test_guidance_not_asked_is_no_fallback(self):
        used = options_used(RunOptions(guidance="none"), _est(), Guidance(np.eye(3), "scale", 0, 0))
        assert used.guidance == "none" and not used.guidance_fallback

    def test_homography_path_has_no_refinement(self):
        used = options_used(RunOptions(loss="cauchy"), _est(general=False, inflation=1.0), None)
        assert used.path == "homography" and used.refine is False and used.loss is None
        assert used.correlated_noise is False

    def test_isotropic_noise_recorded(self):
        used = options_used(RunOptions(), _est(structure=False), None)
        assert used.noise == "isotropic"
        assert any("isotropic" in w for w in option_warnings(RunOptions(), used, None))


class TestReportRecordsWhatWasUsed:
    def test_lt_defaults(self, tmp_path):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                 "--out", tmp_path / "out", "--json", "--no-crosscheck", "--algorithm", "lt",
                 "--configuration", "general"])
        assert r.exit_code == 0, r.output
        u = json.loads(r.stdout)["options_used"]
        assert u["algorithm"] == "lt" and u["refine"] is False and u["loss"] is None
        assert u["linear_rotation_method"] == "nearest rotation to W"
        assert u["guidance"] == "homography" and u["path"] == "general"

    def test_farneback_and_rotation_method_under_refinement(self, tmp_path):
        r = run(["run", SAMPLES / "0004.jpg", SAMPLES / "0005.jpg", "--calib", CALIB,
                 "--out", tmp_path / "out", "--json", "--no-crosscheck", "--flow", "farneback",
                 "--rotation-method", "e"])
        assert r.exit_code == 0, r.output
        assert "shapes only the linear" in r.stderr
        u = json.loads(r.stdout)["options_used"]
        assert u["preset"] is None and u["flow"] == "farneback"
        assert u["refine"] is True and u["rotation_method"] == "sampson refinement"
        assert u["linear_rotation_method"] == "e"

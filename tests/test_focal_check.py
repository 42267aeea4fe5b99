"""focal_check.py: the pair's own evidence against the calibration's focal length.  Noise-free
data give back the focal scale; under the right focal length z^2 is chi-square with one dof
(Monte Carlo); a wrong focal length on the bundled pair is flagged, its own is not."""

import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from twoview_cli.calibration import read_calibration, write_calibration
from twoview_cli.cli.main import cli
from twoview_cli.conditioning import FOCAL_Z
from twoview_cli.focal_check import focal_evidence
from twoview_cli.synthetic import make_scene

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
#: A wide Section-V scene (field of view ~50 deg): the focal length is determined.
SCENE = dict(n_points=150, angle_deg=8.0, T=(1.0, 0.2, -0.3), object_size=6.0, object_distance=8.0,
             image_size=1.0, rounding=False)
FOCAL_PX = 1000.0


def independent(_residuals):
    return 1.0


def _fit(x1, x2, scene):
    t = scene.T / np.linalg.norm(scene.T)
    return focal_evidence(x1, x2, scene.R, t, FOCAL_PX, independent)


def test_noise_free_scale_is_recovered():
    s = make_scene(**SCENE, rng=np.random.default_rng(4))
    assert abs(_fit(s.x1_n, s.x2_n, s).scale - 1.0) < 1e-9
    for true in (1.25, 0.8, 1.02):  # coordinates made with f / true: the pair fits s = true
        e = _fit(s.x1_n * true, s.x2_n * true, s)
        assert abs(e.scale - true) < 1e-7 and e.z > 100


def test_z_squared_is_chi_square_one_under_the_right_focal():
    """N = 300 draws of z^2: its mean has std sqrt(2 / 300) = 0.082 under chi-square(1); the
    tolerance 0.25 (3 of them) detects a z^2 off by 25 %, a std of s off by 12 %."""
    rng = np.random.default_rng(11)
    sigma = 0.5 / FOCAL_PX
    z2 = []
    for _ in range(300):
        s = make_scene(**SCENE, rng=rng)
        x1 = s.x1_n + rng.normal(0, sigma, s.x1_n.shape)
        x2 = s.x2_n + rng.normal(0, sigma, s.x2_n.shape)
        z2.append(_fit(x1, x2, s).z ** 2)
    assert abs(np.mean(z2) - 1.0) < 0.25, np.mean(z2)
    assert np.mean(np.array(z2) > 3.84) < 0.05 + 3 * np.sqrt(0.05 * 0.95 / 300)


def test_a_wrong_focal_length_is_flagged_and_the_right_one_is_not(tmp_path):
    cal = read_calibration(ROOT / "calib" / "fountain-P11.yaml")
    K = cal.K.copy()
    K[0, 0] *= 0.8
    K[1, 1] *= 0.8
    from dataclasses import replace
    write_calibration(tmp_path / "wrong.yaml", replace(cal, K=K))
    outs = {}
    for name, calib in (("wrong", tmp_path / "wrong.yaml"), ("right", ROOT / "calib" / "fountain-P11.yaml")):
        r = CliRunner().invoke(cli, ["run", str(SAMPLES / "0004.jpg"), str(SAMPLES / "0005.jpg"), "--calib",
                                     str(calib), "-o", str(tmp_path / name), "--no-crosscheck", "--json"])
        outs[name] = (r.exit_code, json.loads((tmp_path / name / "report.json").read_text()))
    code, rep = outs["wrong"]
    focal = rep["conditioning"]["focal"]
    assert code == 3 and focal["z"] > FOCAL_Z
    assert abs(focal["scale"] - 1.25) < 0.05                # the true focal: 1 / 0.8
    assert any("check the calibration" in w for w in rep["warnings"])
    code, rep = outs["right"]
    focal = rep["conditioning"]["focal"]
    assert code == 0 and focal["z"] < 3 and abs(focal["scale"] - 1.0) < 0.01

"""cameras.json as ground truth: what is read, and malformed files refused in one line before
any pair runs (a NaN or a matrix that is no rotation reached the summary as an internal error
or as silently wrong errors)."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.cli.main import cli
from twoview_cli.errors import InputError
from twoview_cli.ground_truth import ROTATION_TOL, load_ground_truth

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"


def _with(tmp_path, change) -> Path:
    data = json.loads((SAMPLES / "cameras.json").read_text())
    change(data["cameras"][1])
    p = tmp_path / "cameras.json"
    p.write_text(json.dumps(data))
    return p


def test_bundled_cameras_are_rotations_within_the_tolerance():
    gt = load_ground_truth(SAMPLES / "cameras.json")
    assert sorted(gt) == ["0004.jpg", "0005.jpg", "0006.jpg"]
    for K, R, t in gt.values():
        assert K.shape == R.shape == (3, 3) and t.shape == (3,)
        assert np.abs(R @ R.T - np.eye(3)).max() < ROTATION_TOL / 10 and np.linalg.det(R) > 0


@pytest.mark.parametrize("change, says", [
    (lambda c: c.update(K=[1.0, 2.0, 3.0]), "must be 3 x 3"),
    (lambda c: c.update(t=[0.0, 1.0]), "must be 3 x 3 and t of 3 numbers"),
    (lambda c: c["R"][0].__setitem__(0, float("nan")), "not finite"),
    (lambda c: c.update(R=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]), "not a rotation"),
    (lambda c: c.update(R=[[-1, 0, 0], [0, 1, 0], [0, 0, 1]]), "det -1"),
    (lambda c: c.pop("t"), "no 't' entry"),
])
def test_malformed_entries_are_refused(tmp_path, change, says):
    with pytest.raises(InputError, match="0005.jpg|no 't'") as e:
        load_ground_truth(_with(tmp_path, change))
    assert says in str(e.value) and "not a readable cameras.json" in str(e.value)


def test_batch_refuses_before_any_pair(tmp_path):
    bad = _with(tmp_path, lambda c: c["R"][0].__setitem__(0, float("nan")))
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["batch", str(SAMPLES), "--calib", str(ROOT / "calib" / "fountain-P11.yaml"),
                                 "-o", str(out), "-q", "--ground-truth", str(bad)])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "not finite" in lines[0]
    assert not out.exists() or not any(out.iterdir())

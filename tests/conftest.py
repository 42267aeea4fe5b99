"""Shared helpers.  How the Monte Carlo checks are sized (issue 22), in one place:

* a std estimated from N draws of a k-dof quantity has relative std 1 / sqrt(2 k N) (its
  variance: sqrt(2 / (k N)));
* a covariance S from N draws against C, in Frobenius norm: E ||S - C||^2 / ||C||^2 =
  (1 + r) / N with r = tr(C)^2 / ||C||^2 in [1, dim] (r = 1: one dominant direction);
* "detect a 10 % error" means a std off by 10 % (std ratio 1.1, so 1.21 in variance: a shift of
  0.10 in a std ratio, 0.21 in a covariance's relative Frobenius distance).  With the
  tolerance at 3 sigma (a right prediction fails 0.27 % of seeds) and 95 % power,
  3 sigma + 1.645 sigma <= shift: N >= 1080 / k for a std ratio (tolerance 3 / sqrt(2 k N)),
  N >= 489 (1 + r) for a Frobenius distance.
Each test states its N, its sigma, and what it detects.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest

from twoview_cli.metrics import rel_err_E, rel_err_R, rel_err_T  # noqa: F401 (rel_err_E: shared)
from twoview_cli.synthetic import make_scene


def actual_errors(result, scene) -> tuple[float, float, float]:
    """(E, T-hat, R) relative errors of Sec. V of a MotionResult against a Scene's truth."""
    return (rel_err_E(result.E, scene.E), rel_err_T(result.T, scene.T), rel_err_R(result.R, scene.R))


@pytest.fixture
def scene12():
    return make_scene(12, rounding=False, rng=np.random.default_rng(12))


def write_small_views(folder: Path, names: dict[str, str] | None = None) -> Path:
    """The three bundled fountain views (0004-0006) at half size (768 x 512, INTER_AREA, JPEG
    95) into ``folder`` with their calib.yaml (the bundled calibration scaled_to that size),
    for the tests of batch's machinery (resume, locks, signals, failures), where a pair's cost
    is all they pay for: a half-size pair costs ~0.5 s less than a full one.  names: {name to
    write: bundled name} to rename or repeat views (default: the three as they are)."""
    import cv2

    from twoview_cli.calibration import read_calibration, write_calibration
    root = Path(__file__).resolve().parents[1]
    folder.mkdir(parents=True, exist_ok=True)
    names = names or {n: n for n in ("0004.jpg", "0005.jpg", "0006.jpg")}
    for dst, src in names.items():
        im = cv2.imread(str(root / "samples" / "fountain-P11" / src))
        small = cv2.resize(im, (im.shape[1] // 2, im.shape[0] // 2), interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(folder / dst), small, [cv2.IMWRITE_JPEG_QUALITY, 95])
    cal = read_calibration(root / "calib" / "fountain-P11.yaml")
    write_calibration(folder / "calib.yaml", cal.scaled_to(cal.width // 2, cal.height // 2))
    return folder


@pytest.fixture(scope="session")
def small_views(tmp_path_factory) -> Path:
    """write_small_views once per test process: copy it, do not change it."""
    return write_small_views(tmp_path_factory.mktemp("small") / "seq")


@pytest.fixture(scope="session")
def bundled_run(tmp_path_factory):
    """(result, out): one default ``twoview run --json`` on the bundled pair 0004-0005 into
    out/ (report.json, report.html, points.ply, flow.png), computed once per test process and
    shared, read-only, by test_cli.py, test_report_html.py and test_report_browser.py.
    result: the CliRunner result (its output is the JSON report)."""
    from click.testing import CliRunner

    from twoview_cli.cli.main import cli
    root = Path(__file__).resolve().parents[1]
    samples = root / "samples" / "fountain-P11"
    out = tmp_path_factory.mktemp("bundled-run") / "0004__0005"
    r = CliRunner().invoke(cli, [str(a) for a in ["run", samples / "0004.jpg", samples / "0005.jpg", "--calib",
                                                  root / "calib" / "fountain-P11.yaml", "--out", out, "--json"]],
                           catch_exceptions=False)
    return r, out


@pytest.fixture(scope="session")
def batch_reference(tmp_path_factory, small_views):
    """(seq, out, result): one ``batch -q --no-crosscheck`` (--jobs 1) run over a copy of the
    three bundled views at half size (small_views), computed once per test process and shared
    by test_batch.py and test_batch_reliability.py (their ``reference``); tests that change a
    finished run work on a copy (test_batch.reference_copy).  result: the CliRunner result
    (its stdout, stderr)."""
    from click.testing import CliRunner

    from twoview_cli.cli.main import cli
    root = Path(__file__).resolve().parents[1]
    base = tmp_path_factory.mktemp("ref")
    seq = base / "seq"
    shutil.copytree(small_views, seq)
    r = CliRunner().invoke(cli, [str(a) for a in ["batch", seq, "--calib", root / "calib" / "fountain-P11.yaml",
                                                  "--out", base / "out", "-q", "--no-crosscheck"]],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return seq, base / "out", r


# ---- scheduling under pytest-xdist (order only: every test runs, none is skipped) ----------
#: The longest tests outside the groups below (6-22 s each in a -n 2 run at load 2.6,
#: longest first; Fig. 8 and the planar Monte Carlo moved down after they halved, bench/README
#: "make test"), moved to the front of the collection: with ``--dist loadgroup``
#: (pyproject addopts) xdist hands out the groups (largest first), then single tests one
#: at a time in this order, so the long ones start early on both workers instead of one
#: worker ending the run alone.  A renamed test only loses its place.
LONG_FIRST = (
    "test_batch.py::TestFountainGroundTruth::",
    "test_refine.py::TestCauchyRefinement::test_sandwich_covariance_matches_monte_carlo",
    "test_simulate.py::TestSimulateCommand::test_all_writes_every_experiment",
    "test_weng1989.py::TestSignDecisions::",
    "test_fisheye.py::TestFisheyeCalibrate::test_std_matches_monte_carlo",
    "test_covariance.py::TestFig8Statistics::",
    "test_simulate.py::TestCRB::",
    "test_refine.py::TestRefineMotion::test_more_accurate_than_linear",
    "test_refine.py::TestWeightedRefinement::test_weighted_covariance_matches_monte_carlo",
    "test_refine.py::TestRefinedCovariance::test_matches_monte_carlo",
    "test_homography_noise.py::TestEstimateHomography::test_structure_noise_and_calibration_share",
    "test_batch.py::TestBatchCommand::test_killed_run_leaves_no_incomplete_pair",
    "test_batch_closure.py::TestBatchClosure::test_triplet_row_and_stats",
    "test_cli.py::TestCalib::test_chessboard",
    "test_configuration.py::TestClassifyRates::test_twenty_percent_off_the_plane_is_never_planar",
)


#: The session-scoped runs above: the tests that use one go to one worker (below).
SHARED_RUNS = ("batch_reference", "bundled_run")


def _fixture_group(item) -> str | None:
    """The xdist_group of a test: its module when it uses a module-scoped fixture of it (a
    rendered board set, a browser page), else the shared run it uses (SHARED_RUNS), else
    None.  Tests of one group go to one xdist worker, so the fixture is built once, not once
    per worker."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return None
    for defs in info.name2fixturedefs.values():
        if defs and defs[-1].scope == "module":
            return item.nodeid.split("::")[0]
    return next((name for name in SHARED_RUNS if name in info.names_closure), None)


def pytest_collection_modifyitems(config, items):
    for item in items:
        group = _fixture_group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))

    def rank(item):
        return next((i for i, key in enumerate(LONG_FIRST) if key in item.nodeid), len(LONG_FIRST))
    items.sort(key=rank)            # stable: the rest keep their order


def pytest_configure(config):
    """Under pytest-xdist each worker is one of the machine's cores (make test: -n 2, one BLAS
    thread each): OpenCV's own thread pool would put a second thread on the other worker's
    core, so a worker runs OpenCV on one thread too.  Pools and Dask workers the tests start
    choose their own (batch/execute.py)."""
    import os
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import cv2
        cv2.setNumThreads(1)

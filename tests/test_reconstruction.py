"""batch --reconstruct: the end-to-end model of the bundled views, track linking, a corrupt
image in the middle, and the pure-numpy pieces (keypoints, tracks, alignment, Jacobians)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from twoview_cli.cli.main import cli
from twoview_cli.motion.linalg import rotation_exp
from twoview_cli.correspondences.linked import with_given_points
from twoview_cli.reconstruction.evaluate import pose_errors, umeyama
from twoview_cli.reconstruction.linking import waves
from twoview_cli.reconstruction.matches import PairMatches
from twoview_cli.reconstruction.outputs import centre_covariance
from twoview_cli.reconstruction.tracks import build_keypoints, track_lengths

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
#: Small flow and grid: the three views take seconds, the model is still rigid.
FAST = ["--max-side", "768", "--grid", "24x16", "--no-crosscheck", "-q"]


def run(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def folder_model(out: Path, folder: str) -> Path:
    return out / folder / "reconstruction"


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    """One --reconstruct batch over the three bundled views."""
    tmp = tmp_path_factory.mktemp("recon")
    d = tmp / "views"
    d.mkdir()
    for p in SAMPLES.glob("*.jpg"):
        shutil.copy(p, d / p.name)
    out = tmp / "out"
    res = run(["batch", d, "--calib", CALIB, "-o", out, "--reconstruct",
               "--ground-truth", SAMPLES / "cameras.json", *FAST])
    return res, out, folder_model(out, "views")


class TestReconstructBundled:
    def test_all_registered(self, bundled):
        res, out, model = bundled
        assert res.exit_code == 0, res.output
        m = json.loads((model / "model.json").read_text())
        assert (m["status"], m["registered"], m["unregistered"]) == ("ok", 3, [])
        s = json.loads((out / "summary.json").read_text())
        assert s["stats"]["reconstruction"][0]["registered"] == 3
        assert "model       views: 3/3 images registered" in res.output

    def test_readable_by_pycolmap(self, bundled):
        import pycolmap
        rec = pycolmap.Reconstruction(str(bundled[2] / "sparse" / "0"))
        assert rec.num_reg_images() == 3 and rec.num_points3D() > 50
        # the written intrinsics are the calibration's, unchanged by the mapper
        cams = json.loads((bundled[2] / "cameras.json").read_text())["cameras"]
        K = np.array(json.loads((SAMPLES / "cameras.json").read_text())["cameras"][0]["K"])
        assert np.allclose(cams[0]["K"], K, atol=0.5)

    def test_covariances_positive_definite(self, bundled):
        cams = json.loads((bundled[2] / "cameras.json").read_text())["cameras"]
        for c in cams:
            C = np.array(c["covariance"])
            assert C.shape == (6, 6) and np.allclose(C, C.T, rtol=1e-6, atol=1e-18)
            assert np.linalg.eigvalsh(C).min() > 0
        rel = [c["relative_to_first"] for c in cams if "relative_to_first" in c]
        assert len(rel) == 2                            # every camera but the reference
        for r in rel:
            C = np.array(r["covariance"])
            assert np.allclose(C, C.T, rtol=1e-6, atol=1e-18) and np.linalg.eigvalsh(C).min() > 0
            assert r["rotation_std_deg"] < 1.0          # the pair's own std is ~0.01 deg

    def test_poses_match_ground_truth(self, bundled):
        """Rotations within a tenth of a degree, centres within 1% of the spread: a model in
        one frame (a mix of the pairs' own frames would be off by degrees and by the spread)."""
        g = json.loads((bundled[2] / "model.json").read_text())["ground_truth"]
        assert g["median_relative_rotation_deg"] < 0.1
        assert g["max_centre_error_percent"] < 1.0

    def test_track_of_length_three(self, bundled):
        m = json.loads((bundled[2] / "model.json").read_text())
        assert m["tracks"].get("3", 0) > 50

    def test_points_ply_has_camera_centres(self, bundled):
        head = (bundled[2] / "points.ply").read_bytes()[:400].decode("ascii", "replace")
        n = int(head.split("element vertex ")[1].split()[0])
        m = json.loads((bundled[2] / "model.json").read_text())
        assert n == m["points"] + 3


def corrupt_folder(tmp_path: Path) -> Path:
    """The three bundled views with a corrupt image between 0005 and 0006."""
    d = tmp_path / "views"
    d.mkdir()
    for p in SAMPLES.glob("*.jpg"):
        shutil.copy(p, d / p.name)
    (d / "0005b.jpg").write_bytes(b"\xff\xd8\xff\xe0 not a jpeg" * 50)
    return d


class TestCorruptImage:
    def test_one_model_of_the_rest(self, tmp_path):
        """A corrupt image in the middle: its pairs fail, the other three images still make
        one model (the pair 0005-0006 is sampled where 0004-0005 landed: tracks of 3).  Two
        workers: the linked waves share one pool (parallel.worker_pool)."""
        d = corrupt_folder(tmp_path)
        res = run(["batch", d, "--calib", CALIB, "-o", tmp_path / "out", "--reconstruct",
                   "--jobs", "2", *FAST])
        assert res.exit_code == 4, res.output          # some pairs failed
        m = json.loads((folder_model(tmp_path / "out", "views") / "model.json").read_text())
        assert m["unregistered"] == ["0005b.jpg"]
        assert (m["status"], m["registered"], m["models"]) == ("ok", 3, [3])
        assert all("0005b" in k for k in m["pairs_left_out"]) and len(m["pairs_left_out"]) == 3

    def test_unlinked_pairs_fail_plainly(self, tmp_path):
        """Without linking the two surviving pairs share no track: no model, said in the
        summary, and no reconstruction folder (never a model of unconstrained cameras)."""
        d = corrupt_folder(tmp_path)
        res = run(["batch", d, "--calib", CALIB, "-o", tmp_path / "out", "--reconstruct",
                   "--no-link", *FAST])
        assert res.exit_code == 4, res.output
        assert "model       views: failed: " in res.output
        assert not folder_model(tmp_path / "out", "views").exists()
        s = json.loads((tmp_path / "out" / "summary.json").read_text())
        assert s["stats"]["reconstruction"][0]["status"] == "failed"


class TestTwoImages:
    def test_refused_plainly_before_the_mapper(self, tmp_path):
        """Two views give no model on either of COLMAP's mappers (GLOMAP keeps tracks through
        three or more images): the folder's model fails with the reason, the pair's own
        outputs stay, and no reconstruction folder is written.  (Likewise a folder of three
        whose usable pairs hold two images.)"""
        d = tmp_path / "two"
        d.mkdir()
        for n in ("0004.jpg", "0005.jpg"):
            shutil.copy(SAMPLES / n, d / n)
        res = run(["batch", d, "--calib", CALIB, "-o", tmp_path / "out", "--reconstruct", *FAST])
        assert res.exit_code == 4, res.output
        assert "model       two: failed: a model needs at least 3 images, the pairs that can enter hold 2" in res.output
        assert not folder_model(tmp_path / "out", "two").exists()
        assert (tmp_path / "out" / "two" / "0004__0005" / "report.json").exists()


def _pair(a, b, x1, x2):
    n = len(x1)
    return PairMatches(image1=a, image2=b, x1_px=np.asarray(x1, float), x2_px=np.asarray(x2, float),
                       colours=np.zeros((n, 3), np.uint8), R=np.eye(3), T=np.array([1.0, 0, 0]),
                       cov_omega=None)


class TestTracks:
    def test_landing_sampled_again_links(self):
        rng = np.random.default_rng(1)
        x_a = rng.uniform(0, 500, (20, 2))
        x_b = x_a + [5.0, 0.0]
        x_c = x_b + [4.0, 1.0]
        kp = build_keypoints([_pair("a", "b", x_a, x_b), _pair("b", "c", x_b + 0.1, x_c)])
        assert np.array_equal(track_lengths(kp), np.full(20, 3))

    def test_unshared_points_stay_pairs(self):
        rng = np.random.default_rng(2)
        x_a = rng.uniform(0, 500, (20, 2))
        kp = build_keypoints([_pair("a", "b", x_a, x_a + 5), _pair("b", "c", x_a + 50, x_a + 60)])
        assert np.array_equal(track_lengths(kp), np.full(40, 2))

    def test_waves_follow_image_one(self, tmp_path):
        from twoview_cli.batch.plan import PairJob
        names = ["img1.jpg", "img2.jpg", "img10.jpg"]
        jobs = [PairJob("f", Path(names[i]), Path(names[j]), None, tmp_path)
                for i, j in ((1, 2), (0, 2), (0, 1))]
        assert waves(jobs) == [[1, 2], [0]]


class TestWithGivenPoints:
    def test_given_points_take_their_cells(self):
        grid, size = (4, 3), (400, 300)
        xs, ys = np.meshgrid(np.arange(4) * 100 + 50.0, np.arange(3) * 100 + 50.0)
        samples = np.column_stack([xs.ravel(), ys.ravel()])          # row by row
        given = np.array([[10.0, 10.0], [45.5, 52.25], [260.0, 140.0], [-5.0, 10.0]])
        out = with_given_points(samples, given, size, grid)
        assert out.shape == samples.shape
        assert np.array_equal(out[0], given[1])         # cell (0, 0): the one nearest its sample
        assert np.array_equal(out[1 * 4 + 2], given[2])  # cell (2, 1)
        changed = np.flatnonzero((out != samples).any(1))
        assert changed.tolist() == [0, 6]               # the point outside is ignored

    def test_wrong_shape(self):
        from twoview_cli.errors import ShapeError
        with pytest.raises(ShapeError):
            with_given_points(np.zeros((12, 2)), np.zeros((3, 3)), (400, 300), (4, 3))


class TestAlignment:
    def test_similarity_recovered(self):
        rng = np.random.default_rng(3)
        src = rng.normal(size=(8, 3))
        R = rotation_exp(rng.normal(size=3))
        dst = 2.5 * src @ R.T + [1.0, -2.0, 0.5]
        sim = umeyama(src, dst)
        assert abs(sim.scale - 2.5) < 1e-9 and np.allclose(sim.R, R, atol=1e-9)
        assert np.allclose(sim.t, [1.0, -2.0, 0.5], atol=1e-9)

    def test_exact_model_has_no_error(self):
        rng = np.random.default_rng(4)
        gt, model = {}, {}
        for k in range(5):
            w = rng.normal(size=3) * 0.3
            R, t = rotation_exp(w), rng.normal(size=3)
            gt[f"{k}"] = (np.eye(3), R, t)
            model[f"{k}"] = (R, 0.5 * t)                  # the same cameras at half the scale
        e = pose_errors(model, gt)
        assert e.centre_error.max() < 1e-9 and e.relative_rotation_deg.max() < 1e-6


class TestCentreCovariance:
    def test_jacobian_by_finite_differences(self):
        rng = np.random.default_rng(5)
        R, t = rotation_exp(rng.normal(size=3)), rng.normal(size=3)
        J = np.zeros((3, 6))
        h = 1e-6
        for k in range(6):
            d = np.zeros(6)
            d[k] = h
            Rp, tp = rotation_exp(d[:3]) @ R, t + d[3:]
            J[:, k] = (-Rp.T @ tp - (-R.T @ t)) / h
        for k in range(6):                       # a unit covariance per direction -> J[:, k]
            C = np.zeros((6, 6))
            C[k, k] = 1.0
            assert np.allclose(centre_covariance(R, t, C), np.outer(J[:, k], J[:, k]), atol=1e-5)


class TestClosureGate:
    """The gate on synthetic pair summaries of five views: exact rotations close; one bad pair
    is found and only it is left out."""

    def _summaries(self, bad=None, tmp=Path("/nonexistent")):
        from twoview_cli.batch.plan import PairJob
        from twoview_cli.batch.record import PairSummary
        rng = np.random.default_rng(6)
        Rw = [rotation_exp(rng.normal(size=3) * 0.2) for _ in range(5)]
        names = [f"{k}.jpg" for k in range(5)]
        jobs, sums = [], []
        for i, j in [(i, i + 1) for i in range(4)] + [(i, i + 2) for i in range(3)]:
            R = Rw[j] @ Rw[i].T
            if (i, j) == bad:
                R = rotation_exp([0.01, 0.0, 0.0]) @ R      # 0.57 deg off, sigma 0.01 deg
            jobs.append(PairJob("f", Path(names[i]), Path(names[j]), None, tmp))
            sums.append(PairSummary(folder="f", image1=names[i], image2=names[j], status="ok",
                                    out_dir=str(tmp), R=R, T=np.array([1.0, 0, 0]),
                                    cov_omega=np.eye(3) * np.radians(0.01) ** 2,
                                    cov_T=np.eye(3) * 1e-4, cov_omega_T=np.zeros((3, 3))))
        return jobs, sums

    def test_exact_pairs_pass(self):
        from twoview_cli.reconstruction.gate import closure_rejections
        assert closure_rejections(*self._summaries()) == {}

    def test_bad_consecutive_pair_found(self):
        from twoview_cli.reconstruction.gate import closure_rejections
        assert list(closure_rejections(*self._summaries(bad=(1, 2)))) == ["1__2"]

    def test_bad_wide_pair_found(self):
        from twoview_cli.reconstruction.gate import closure_rejections
        assert list(closure_rejections(*self._summaries(bad=(1, 3)))) == ["1__3"]


class TestModelCovariance:
    def test_pose_covariance_by_monte_carlo(self):
        """A synthetic model (pycolmap.synthesize_dataset: 4 views, 80 points, PINHOLE) with
        0.5 px Gaussian noise on every observation, adjusted 120 times from the truth: the
        scatter of a camera's rotation (omega, left perturbation) and translation against
        model_covariance's prediction (trial 0, inflation 1).  120 trials x 3 dof put the
        trace ratio's std near 0.075; +-35% is about 4.5 std.  This is the check that found
        COLMAP's rotation blocks in the quaternion's half angle (a ratio of 4.4 before)."""
        import pycolmap
        from twoview_cli.motion.linalg import rotation_log
        from twoview_cli.reconstruction.covariance import model_covariance
        from twoview_cli.reconstruction.engine import quiet_colmap
        o = pycolmap.SyntheticDatasetOptions()
        o.num_rigs, o.num_cameras_per_rig, o.num_frames_per_rig, o.num_points3D = 1, 1, 4, 80
        o.camera_model_id = pycolmap.CameraModelId.PINHOLE
        o.camera_params = [1000.0, 1000.0, 512.0, 384.0]
        o.num_points2D_without_point3D = 0
        with quiet_colmap():
            truth = pycolmap.synthesize_dataset(o)
        ids = sorted(truth.reg_image_ids())
        M0 = np.asarray(truth.image(ids[1]).cam_from_world().matrix())
        rng = np.random.default_rng(10)
        w, dt, pred, sigma = [], [], None, []
        for k in range(120):
            rec = pycolmap.Reconstruction(truth)
            for iid in ids:
                for p in rec.image(iid).points2D:
                    p.xy = p.xy + rng.normal(0.0, 0.5, 2)
            with quiet_colmap():
                cov = model_covariance(rec)
            M = np.asarray(rec.image(ids[1]).cam_from_world().matrix())
            w.append(rotation_log(M[:, :3] @ M0[:, :3].T))
            dt.append(M[:, 3] - M0[:, 3])
            sigma.append(cov.sigma_px)
            pred = cov.cov[ids[1]] if pred is None else pred
        assert abs(np.mean(sigma) - 0.5) < 0.05
        assert 0.65 < np.trace(np.cov(np.array(w).T)) / np.trace(pred[:3, :3]) < 1.35
        assert 0.65 < np.trace(np.cov(np.array(dt).T)) / np.trace(pred[3:, 3:]) < 1.35


def _synthetic_model(frames, points, seed=0):
    import pycolmap
    from twoview_cli.reconstruction.engine import quiet_colmap
    o = pycolmap.SyntheticDatasetOptions()
    o.num_rigs, o.num_cameras_per_rig, o.num_frames_per_rig, o.num_points3D = 1, 1, frames, points
    o.camera_model_id = pycolmap.CameraModelId.PINHOLE
    o.camera_params = [1000.0, 1000.0, 512.0, 384.0]
    o.num_points2D_without_point3D = 0
    pycolmap.set_random_seed(seed)
    with quiet_colmap():
        return pycolmap.synthesize_dataset(o)


class TestScaleHinges:
    """hinges.py on synthetic models (pycolmap.synthesize_dataset, every point seen by every
    view), with observations deleted so that one view alone ties two groups of views."""

    def _hinged(self):
        rec = _synthetic_model(6, 300)
        ids = sorted(rec.reg_image_ids())
        small, hinge = set(ids[:2]), ids[2]                 # views 1, 2 | 3 | 4, 5, 6
        for k, pid in enumerate(list(rec.point3D_ids())):
            gone = set(ids[3:]) if k % 2 else small          # each point sees one side only
            obs = [(e.image_id, e.point2D_idx) for e in rec.point3D(pid).track.elements]
            for iid, idx in obs:
                if iid in gone and rec.image(iid).points2D[idx].has_point3D():
                    rec.delete_observation(iid, idx)
        return rec, ids, small, hinge

    def test_hinge_found_and_cut(self):
        from twoview_cli.reconstruction.hinges import split_hinges
        rec, ids, small, hinge = self._hinged()
        models, notes = split_hinges(rec)
        names = [{m.image(i).name for i in m.reg_image_ids()} for m in models]
        name = {i: rec.image(i).name for i in ids}
        assert names == [{name[i] for i in ids[2:]}, {name[i] for i in small}]
        assert notes == [{"hinge": name[hinge],
                          "parts": [sorted(name[i] for i in ids[2:]), sorted(name[i] for i in small)]}]
        assert rec.num_reg_images() == 6                      # the input is left as it was

    def test_rigid_model_untouched(self):
        from twoview_cli.reconstruction.hinges import split_hinges
        rec = _synthetic_model(5, 100)
        models, notes = split_hinges(rec)
        assert models == [rec] and notes == []

    def test_covariance_after_a_view_is_dropped(self):
        """estimate_ba_covariance refuses a model holding a frame without a pose (the
        turntable box: 'Frame does not have a valid pose'); drop_weak_images drops them."""
        from twoview_cli.reconstruction.covariance import model_covariance
        from twoview_cli.reconstruction.engine import quiet_colmap
        from twoview_cli.reconstruction.run import drop_weak_images
        rec = _synthetic_model(5, 120)
        first = sorted(rec.reg_image_ids())[0]
        rec.deregister_frame(rec.image(first).frame_id)
        with quiet_colmap():
            cov = model_covariance(drop_weak_images(rec))
        assert set(cov.cov) == set(rec.reg_image_ids()) and len(cov.cov) == 4


class TestContradictions:
    """evaluate.contradictions and run.checked_models: a model whose pose of one view is 2 deg
    off what the pairs measured (each pair's std 0.05 deg: 40 std) is caught, and the global
    mapper's model is replaced by the incremental one's when that one agrees."""

    @staticmethod
    def _pairs(rec, std_deg=0.05):
        from twoview_cli.reconstruction.evaluate import model_poses
        from twoview_cli.reconstruction.matches import PairMatches
        poses = model_poses(rec)
        names = sorted(poses)
        cov = np.radians(std_deg) ** 2 / 3 * np.eye(3)
        out = []
        for a, b in zip(names, names[1:]):
            (Ra, ta), (Rb, tb) = poses[a], poses[b]
            R = Rb @ Ra.T
            t = tb - R @ ta
            out.append(PairMatches(image1=a, image2=b, x1_px=np.zeros((0, 2)), x2_px=np.zeros((0, 2)),
                                   colours=np.zeros((0, 3), np.uint8), R=R, T=t / np.linalg.norm(t),
                                   cov_omega=cov, cov_T=cov))
        return out

    @staticmethod
    def _turned(rec, deg=2.0):
        import pycolmap
        from twoview_cli.synthetic import rotation_matrix
        out = pycolmap.Reconstruction(rec)
        iid = sorted(out.reg_image_ids())[2]
        frame = out.frame(out.image(iid).frame_id)
        pose = frame.rig_from_world
        turn = pycolmap.Rigid3d(pycolmap.Rotation3d(rotation_matrix((0, 1, 0), deg)), np.zeros(3))
        frame.rig_from_world = turn * pose
        return out, out.image(iid).name

    def test_turned_view_contradicts_its_pairs(self):
        from pathlib import Path
        from twoview_cli.reconstruction.evaluate import contradictions
        rec = _synthetic_model(5, 100)
        pairs = self._pairs(rec)
        assert contradictions(rec, pairs) == []
        bad, name = self._turned(rec)
        found = contradictions(bad, pairs)
        assert {c["pair"] for c in found} == {f"{Path(p.image1).stem}__{Path(p.image2).stem}"
                                              for p in pairs if name in (p.image1, p.image2)}
        assert all(30 < c["rotation_z"] < 50 for c in found)

    def test_incremental_replaces_a_contradicted_global_model(self, monkeypatch):
        from twoview_cli.reconstruction import run as runmod
        rec = _synthetic_model(5, 100)
        bad, _ = self._turned(rec)
        built = {"global": bad, "incremental": rec}
        monkeypatch.setattr(runmod, "build_models",
                            lambda names, d, cal, pairs, o: ([built[o.mapper]], [], None))
        base = {"mapper": "global"}
        models, _ = runmod.checked_models([], None, None, self._pairs(rec),
                                          runmod.ReconstructOptions(mapper="global"), base)
        assert models == [rec] and base["mapper"] == "incremental"
        assert base["contradicted_pairs"] == [] and "contradicted 2 pair(s)" in base["mapper_fallback"]


def test_summary_line_says_what_the_check_found():
    from twoview_cli.cli.batch import model_line
    from twoview_cli.reconstruction.run import FolderModel
    m = FolderModel(folder="seq", status="ok", out_dir="/o", images=5, registered=5, models=(5,),
                    points=100, mean_reprojection_px=0.1,
                    contradicted_pairs=[{"pair": "a__b", "rotation_z": 12.0, "translation_z": 1.0}],
                    mapper_fallback="the global mapper's model contradicted 2 pair(s)").to_json()
    line = model_line(m)
    assert "contradicted 2 pair(s)" in line
    assert "warning: its poses contradict pair(s) a__b by more than 10 of their std" in line
    clean = model_line(FolderModel(folder="seq", status="ok", out_dir="/o", images=5, registered=5,
                                   models=(5,), points=100, mean_reprojection_px=0.1).to_json())
    assert "contradict" not in clean and len(clean.splitlines()) == 1

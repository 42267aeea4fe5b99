"""One folder's model from its pairs: which pairs enter, the keypoints and tracks, the COLMAP
database, the mapper, the covariance, the files.  Silent; raises TwoviewError subclasses."""

import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..calibration import Calibration
from ..errors import EstimationError, InputError
from .matches import MATCHES_FILE, PairMatches
from .evaluate import evaluate_model, pair_consistency
from .tracks import MERGE_PX, build_keypoints, track_lengths

#: Folder of the model inside OUT/<folder>/.
MODEL_DIR = "reconstruction"
#: A registered image that sees fewer 3-D points than this is not held by the model (its pose
#: came from the rotation and translation averaging alone): it is taken out.
MIN_IMAGE_POINTS = 20
#: Fewest images of a folder's model: from two views neither of COLMAP's mappers builds one
#: (GLOMAP keeps only tracks through three or more images; the incremental mapper discards
#: its initial pair, measured on the bundled 0004-0005 with its start relaxed to 2 degrees).
MIN_IMAGES = 3


@dataclass(frozen=True)
class ReconstructOptions:
    """mapper: "global" (GLOMAP) or "incremental" (COLMAP); merge_px: positions of one image
    this close are one keypoint (tracks.py); closure_p: pairs whose triplets all fail the
    closure test at this p-value are left out (gate.py; 0: none); seed, threads: the mapper's."""

    mapper: str = "global"
    closure_p: float = 1e-3
    merge_px: float = MERGE_PX
    seed: int = 0
    threads: int = -1

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class FolderModel:
    """What a folder's reconstruction gave: status "ok" (one model), "split" (several: said
    plainly in ``error``) or "failed" (reason in ``error``, no files).  models: images
    registered in each model, largest first; unregistered: images in no model; pairs_used /
    pairs_left_out {"a__b": reason}; tracks: counts of track lengths {length: n};
    scale_hinges: where a model was cut because one image alone tied its parts' scales
    (hinges.split_hinges: [{"hinge", "parts"}]); contradicted_pairs: the pairs the model's
    poses contradict (evaluate.contradictions); mapper_fallback: why the incremental mapper
    replaced the global one (checked_models), or None."""

    folder: str
    status: str
    out_dir: str
    images: int
    registered: int = 0
    models: tuple[int, ...] = ()
    unregistered: tuple[str, ...] = ()
    pairs_used: int = 0
    pairs_left_out: dict = field(default_factory=dict)
    tracks: dict = field(default_factory=dict)
    points: int = 0
    mean_reprojection_px: float | None = None
    sigma_px: float | None = None
    covariance_inflation: float | None = None
    mapper: str = ""
    time_s: float = 0.0
    error: str | None = None
    ground_truth: dict | None = None
    pairs_vs_model: dict | None = None
    scale_hinges: list = field(default_factory=list)
    contradicted_pairs: list = field(default_factory=list)
    mapper_fallback: str | None = None

    def to_json(self) -> dict:
        d = asdict(self)
        d["models"], d["unregistered"] = list(self.models), list(self.unregistered)
        return d


def load_pairs(summaries: Sequence, rejected: dict[str, str] | None = None
               ) -> tuple[list[PairMatches], dict[str, str]]:
    """The matches of every pair that may enter (status ok, not degenerate, not ``rejected``
    {"a__b": reason} by the closure gate, saved), and why each other pair is left out."""
    pairs, left = [], {}
    for s in summaries:
        key = f"{Path(s.image1).stem}__{Path(s.image2).stem}"
        if s.status != "ok":
            left[key] = f"{s.status}: {s.error}"
            continue
        if rejected and key in rejected:
            left[key] = f"closure: {rejected[key]}"
            continue
        try:
            pairs.append(PairMatches.read(Path(s.out_dir) / MATCHES_FILE))
        except InputError:
            left[key] = f"no {MATCHES_FILE} (made without --reconstruct): rerun with --overwrite"
    return pairs, left


def drop_weak_images(rec, min_points: int = MIN_IMAGE_POINTS):
    """Deregister (in place) every image of ``rec`` that sees fewer than min_points 3-D points,
    until none is left, then drop the images the model does not pose (``tear_down``:
    estimate_ba_covariance fails on a frame without a pose).  -> rec."""
    while True:
        weak = [i for i in rec.reg_image_ids() if rec.image(i).num_points3D < min_points]
        if not weak:
            rec.tear_down()
            return rec
        for i in weak:
            rec.deregister_frame(rec.image(i).frame_id)


def distinct_models(models: Sequence) -> tuple[list, list[dict]]:
    """The models largest first, each without its weakly held images (drop_weak_images), cut
    at its scale hinges (hinges.py), with at least two images, and without those that only
    repeat images of a larger one (the incremental mapper's overlapping sub-models).
    -> (models, the hinges' notes)."""
    from .hinges import split_hinges
    kept, seen, notes, parts = [], set(), [], []
    for rec in models:
        cut, more = split_hinges(drop_weak_images(rec))
        parts += [drop_weak_images(r) for r in cut]
        notes += more
    for rec in sorted((r for r in parts if r.num_reg_images() >= 2), key=lambda r: -r.num_reg_images()):
        names = {rec.image(i).name for i in rec.reg_image_ids()}
        if names and not names & seen:
            kept.append(rec)
            seen |= names
    return kept, notes


def build_models(names: Sequence[str], image_dir: Path, calib: Calibration,
                 pairs: Sequence[PairMatches], options: ReconstructOptions):
    """-> (models largest first, the scale hinges' notes, Keypoints).  Raises EstimationError
    when no model comes out."""
    from .engine import quiet_colmap, run_mapper, write_database
    if not pairs:
        raise EstimationError("no pair of the folder can enter a model (every pair failed or "
                              "was left out)")
    seen = {n for p in pairs for n in (p.image1, p.image2)}
    if len(seen) < MIN_IMAGES:
        raise EstimationError(f"a model needs at least {MIN_IMAGES} images, the pairs that can "
                              f"enter hold {len(seen)} (a pair's own outputs are its two-view model)")
    kp = build_keypoints(pairs, options.merge_px)
    with tempfile.TemporaryDirectory(prefix="twoview-model-") as work, quiet_colmap():
        write_database(Path(work) / "database.db", names, calib, kp, pairs)
        models = run_mapper(options.mapper, Path(work) / "database.db", image_dir, work,
                            options.seed, options.threads)
    return (*distinct_models(models), kp)


def covariances(models: Sequence, inflation: float = 1.0) -> list:
    """model_covariance of each model (None where COLMAP cannot give one)."""
    from .covariance import model_covariance
    from .engine import quiet_colmap
    out = []
    for rec in models:
        try:
            with quiet_colmap():
                out.append(model_covariance(rec, inflation))
        except EstimationError:
            out.append(None)
    return out


def checked_models(names, image_dir: Path, calib: Calibration, pairs: Sequence[PairMatches],
                   options: ReconstructOptions, base: dict):
    """build_models, then the pairs the largest model contradicts (evaluate.contradictions);
    when the global mapper's model contradicts any, the incremental mapper's is built from
    the same pairs and kept if it contradicts fewer.  Records scale_hinges, mapper,
    contradicted_pairs and mapper_fallback in ``base``.  -> (models, Keypoints)."""
    from .evaluate import contradictions
    models, base["scale_hinges"], kp = build_models(names, image_dir, calib, pairs, options)
    bad = contradictions(models[0], pairs) if models else []
    if bad and options.mapper == "global":
        try:
            other, hinges, kp2 = build_models(names, image_dir, calib, pairs,
                                              replace(options, mapper="incremental"))
        except EstimationError:                # no incremental model: the global one stands
            other = []
        again = contradictions(other[0], pairs) if other else bad
        if len(again) < len(bad):
            base["mapper_fallback"] = (f"the global mapper's model contradicted {len(bad)} "
                                       f"pair(s) ({bad[0]['pair']}, ...): the incremental "
                                       f"mapper's contradicts {len(again)}")
            models, base["scale_hinges"], kp, bad = other, hinges, kp2, again
            base["mapper"] = "incremental"
    base["contradicted_pairs"] = bad
    return models, kp


def reconstruct_folder(folder: str, image_dir: str | Path, names: Sequence[str],
                       calib: Calibration, summaries: Sequence, out_dir: str | Path,
                       options: ReconstructOptions = ReconstructOptions(),
                       ground_truth=None, rejected: dict[str, str] | None = None) -> FolderModel:
    """The model of one folder from its pairs' summaries (and their matches.npz), written to
    ``out_dir`` as one set (outputs.py).  names: every image of the folder, in order; calib:
    the folder's calibration at the images' size.  -> FolderModel ("failed" with the reason,
    nothing written, when no model can be built).  Raises OutputError when out_dir cannot be
    written.  rejected: {"a__b": reason} pairs the closure gate leaves out."""
    from ..batch.commit import commit_pair
    from .outputs import cameras_json, write_model_files
    t0 = time.perf_counter()
    pairs, left = load_pairs(summaries, rejected)
    base = dict(folder=folder, out_dir=str(out_dir), images=len(names), mapper=options.mapper,
                pairs_left_out=left, pairs_used=len(pairs))
    try:
        models, kp = checked_models(names, Path(image_dir), calib, pairs, options, base)
        if not models:
            raise EstimationError(f"COLMAP's model holds no two images with {MIN_IMAGE_POINTS} "
                                  "3-D points each: the pairs' tracks do not tie the images "
                                  "together (try --link, or more pairs: --pairs all)")
        covs = covariances(models, float(np.median([p.inflation for p in pairs])))
    except EstimationError as e:
        return FolderModel(status="failed", error=str(e), time_s=time.perf_counter() - t0, **base)
    result = summarize_models(models, covs, names, kp, base, ground_truth)
    result = replace(result, time_s=time.perf_counter() - t0,
                     pairs_vs_model=pair_consistency(models[0], covs[0], pairs))
    cams = cameras_json(models, names, covs)
    commit_pair(Path(out_dir), lambda stage: write_model_files(
        stage, models, cams, {"schema": "twoview.model/1", "options": options.to_dict(),
                              **result.to_json()}))
    return result


def summarize_models(models, covs, names, kp, base: dict, ground_truth) -> FolderModel:
    """The FolderModel of built models (status ok or split, track lengths, ground truth)."""
    sizes = tuple(int(r.num_reg_images()) for r in models)
    got = {r.image(i).name for r in models for i in r.reg_image_ids()}
    lengths = track_lengths(kp)
    status, error = "ok", None
    if len(models) > 1:
        status = "split"
        hinges = [h["hinge"] for h in base.get("scale_hinges", ()) if h["hinge"]]
        why = (f"only {', '.join(hinges)} tied their scales (a hinge: cut)" if hinges
               else "no pair links them")
        error = (f"the folder gave {len(models)} separate models ({' + '.join(map(str, sizes))} "
                 f"images): {why}; each is in its own scale and frame")
    rec = models[0]
    gt = None if ground_truth is None else evaluate_model(rec, covs[0], ground_truth)
    return FolderModel(status=status, error=error, registered=len(got), models=sizes,
                       unregistered=tuple(n for n in names if n not in got),
                       tracks={int(k): int(v) for k, v in zip(*np.unique(lengths, return_counts=True))},
                       points=int(sum(r.num_points3D() for r in models)),
                       mean_reprojection_px=float(rec.compute_mean_reprojection_error()),
                       sigma_px=None if covs[0] is None else covs[0].sigma_px,
                       covariance_inflation=None if covs[0] is None else covs[0].inflation,
                       ground_truth=gt, **base)

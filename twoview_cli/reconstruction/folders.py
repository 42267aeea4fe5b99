"""``batch --reconstruct``: one model per folder of a batch, after its pairs ran (the pairs go
through the batch's pool or Dask cluster; each folder's mapper runs here, on one machine)."""

from collections.abc import Sequence
from pathlib import Path

from ..batch.plan import PairJob, list_images
from .gate import closure_rejections
from .run import MODEL_DIR, FolderModel, ReconstructOptions, reconstruct_folder


def image_size(path: str | Path) -> tuple[int, int]:
    """(width, height) from the image's header (Pillow; no decoding)."""
    from PIL import Image
    with Image.open(path) as im:
        return im.size


def reconstruct_batch(dirs: Sequence[str | Path], jobs: Sequence[PairJob], summaries: Sequence,
                      out: str | Path, options: ReconstructOptions = ReconstructOptions(),
                      ground_truth=None) -> list[FolderModel]:
    """The model of every folder of a batch (plan_batch's jobs and run_batch's summaries, in
    the same order), in OUT/<folder>/reconstruction/.  -> one FolderModel per folder."""
    out, models = Path(out), []
    for d in map(Path, dirs):
        label = d.resolve().name
        mine = [(j, s) for j, s in zip(jobs, summaries) if j.folder == label]
        if not mine:
            continue
        names = [p.name for p in list_images(d)]
        ok = [j for j, s in mine if s.status == "ok"]
        calib = mine[0][0].calib
        if ok:
            calib = calib.scaled_to(*image_size(ok[0].image1))
        rejected = closure_rejections([j for j, _ in mine], [s for _, s in mine], options.closure_p)
        models.append(reconstruct_folder(label, d, names, calib, [s for _, s in mine],
                                         out / label / MODEL_DIR, options, ground_truth, rejected))
    return models

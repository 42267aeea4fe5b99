"""One model per folder (``twoview batch --reconstruct``) on COLMAP's engine: the pairs'
correspondences and two-view geometries go into a pycolmap database, pycolmap's mapper
(GLOMAP's global one by default, or COLMAP's incremental one) builds the model.

- ``matches``    PairMatches: what a pair keeps for a model (matches.npz beside its outputs)
- ``tracks``     keypoints of every image and the track lengths (pure numpy)
- ``engine``     the pycolmap database and the mapper call (the pycolmap adapter of this room)
- ``covariance`` each camera's covariance from the final model (estimate_ba_covariance)
- ``evaluate``   similarity alignment to ground truth, centre and rotation errors, coverage
- ``outputs``    sparse/0, points.ply, cameras.json, model.json: one set
- ``run``        reconstruct_folder: one folder's model, FolderModel
- ``folders``    reconstruct_batch: every folder of a batch
"""

from .folders import reconstruct_batch
from .matches import MATCHES_FILE, PairMatches
from .run import MODEL_DIR, FolderModel, ReconstructOptions, reconstruct_folder

__all__ = ["MATCHES_FILE", "MODEL_DIR", "FolderModel", "PairMatches", "ReconstructOptions",
           "reconstruct_batch", "reconstruct_folder"]

"""``twoview batch``: plan the pairs of many image folders, run each through the same
``pipeline.run_pair`` as ``twoview run``, commit each pair's outputs atomically, resume, run on
the local process pool or a Dask cluster, and summarise (with ground truth when given).

One job per module, in the order a batch runs:

- ``plan``     PairJob, natural sorting, --pairs, plan_batch, the calibration hash
- ``lock``     batch_lock: one batch per output folder (flock on OUT/.twoview-batch.lock)
- ``commit``   the commit protocol of a pair folder and its completion marker
- ``execute``  process_pair (one pair) and run_batch (this process, parallel.map_unordered, Dask)
- ``record``   PairSummary, the typed row of one pair, built once from the report
- ``closure``  --closure: the triplets i, i+1, i+2, their closure tests and calibration plot
- ``summary``  ground truth, statistics, summary.csv / .json / .png written as one set
- ``plot``     summary.png

Silent like the rest of the library: progress goes through a callback.
"""

from .closure import CLOSURE_COLUMNS, TripletSummary, closure_stats, triplets
from .commit import MARKER, MARKER_SCHEMA, commit_pair, completed_summary, remove_stale_staging
from .execute import MAX_WORKERS, process_pair, run_batch
from .lock import LOCK_NAME, batch_lock
from .plan import (FOLDER_CALIB, IMAGE_SUFFIXES, PairJob, calibration_sha256, list_images,
                   natural_key, pair_indices, parse_pairs, plan_batch)
from .record import COLUMNS, PairSummary
from .summary import SCHEMA, add_ground_truth, summarize, summary_csv, write_files, write_summary

__all__ = [
    "CLOSURE_COLUMNS", "COLUMNS", "TripletSummary", "closure_stats", "triplets", "FOLDER_CALIB", "IMAGE_SUFFIXES", "LOCK_NAME", "MARKER", "MARKER_SCHEMA",
    "MAX_WORKERS", "SCHEMA", "PairJob", "PairSummary", "add_ground_truth", "batch_lock",
    "calibration_sha256", "commit_pair", "completed_summary", "list_images", "natural_key",
    "pair_indices", "parse_pairs", "plan_batch", "process_pair", "remove_stale_staging",
    "run_batch", "summarize", "summary_csv", "write_files", "write_summary",
]

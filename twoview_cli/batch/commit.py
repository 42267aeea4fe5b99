"""The commit protocol of a pair's folder (what makes ``--resume`` and ``--overwrite`` safe).

A pair's files are written into a hidden staging folder ``OUT/<folder>/.<pair>.partial-*``; the
completion marker ``.twoview-complete.json`` (the pair's PairSummary, the options and the
calibration's hash) is written last, and only then is the staging folder renamed to
``OUT/<folder>/<pair>/``.  A folder under a pair's name therefore always holds a complete
result.  An older result is moved aside to ``.<pair>.old-*`` just before the rename and removed
after it; a failed redo never touches it.  The next run removes stale staging folders and
puts back an ``.old-*`` folder whose pair folder is missing (killed between the two renames).
"""

import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from ..errors import OutputError
from ..run_options import RunOptions
from .plan import PairJob, calibration_sha256
from .record import PairSummary

if TYPE_CHECKING:
    from ..calibration import Calibration

MARKER = ".twoview-complete.json"
#: Schema of the completion marker (2 added the PairSummary and the calibration hash; 3: the
#: pixel thresholds became pixels of the flow's resolution, run_options.RunOptions, so a pair of
#: a larger image made before means other thresholds under the same options); markers of other
#: versions are redone by --resume.
MARKER_SCHEMA = "twoview.batch-pair/3"

T = TypeVar("T")


def normal_dir_mode() -> int:
    """0o777 & ~umask: the mode ``mkdir`` gives (mkdtemp gives 0o700, which would lock other
    users and other cluster nodes out of the pair folders)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o777 & ~umask


def commit_pair(out_dir: str | Path, write: Callable[[Path], T]) -> T:
    """Call ``write(stage)`` on a fresh hidden staging folder beside ``out_dir``, then rename it
    onto ``out_dir`` (replacing an older one only now that the new one is complete).
    -> what ``write`` returned.

    If ``write`` raises, or the process dies before the rename, nothing changes under
    ``out_dir``'s name.  Raises OutputError when the staging folder cannot be made or renamed;
    re-raises what ``write`` raised.
    """
    out_dir = Path(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
        os.chmod(stage, normal_dir_mode())
    except OSError as e:
        raise OutputError(f"cannot create a folder in {out_dir.parent}: {e.strerror or e}") from e
    try:
        value = write(stage)
        _swap_in(stage, out_dir)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return value


def _swap_in(stage: Path, out_dir: Path) -> None:
    try:
        if not out_dir.exists():
            os.rename(stage, out_dir)
            return
        old = out_dir.parent / f".{out_dir.name}.old-{uuid.uuid4().hex}"
        os.rename(out_dir, old)
        try:
            os.rename(stage, out_dir)
        except OSError:
            os.rename(old, out_dir)
            raise
    except OSError as e:
        raise OutputError(f"cannot rename {stage} to {out_dir}: {e.strerror or e}") from e
    shutil.rmtree(old, ignore_errors=True)


def write_marker(stage: Path, summary: PairSummary, options: RunOptions, calib: "Calibration") -> None:
    """Write the completion marker into ``stage`` (atomically): the summary, the RunOptions
    and the calibration's hash.  Raises OutputError when it cannot be written."""
    from ..fileio import write_bytes_atomic
    marker = {"schema": MARKER_SCHEMA, "summary": summary.to_json(),
              "options": options.to_dict(), "calibration_sha256": calibration_sha256(calib)}
    path = Path(stage) / MARKER
    try:
        write_bytes_atomic(path, json.dumps(marker, indent=2, allow_nan=False) + "\n")
    except OSError as e:
        if isinstance(e, OutputError):
            raise
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from e


def completed_summary(job: PairJob, options: RunOptions) -> PairSummary | None:
    """The stored summary of ``job`` when its folder holds a complete result made with the same
    options, calibration and images (marked ``resumed``), else None (redo it)."""
    try:
        marker = json.loads((job.out_dir / MARKER).read_text())
        if (marker.get("schema") != MARKER_SCHEMA or marker.get("options") != options.to_dict()
                or marker.get("calibration_sha256") != calibration_sha256(job.calib)):
            return None
        s = PairSummary.from_json(marker["summary"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    if (s.folder, s.image1, s.image2) != (job.folder, job.image1.name, job.image2.name):
        return None
    return s.replace(resumed=True, out_dir=str(job.out_dir))


def remove_stale_staging(folders: Iterable[str | Path]) -> None:
    """Clean up after interrupted runs in the given sequence output folders: remove the staging
    folders (``.<pair>.partial-*``) and the moved-aside old results (``.<pair>.old-*``), except
    that an old result whose pair folder is missing is put back (it is complete)."""
    for parent in map(Path, set(folders)):
        if not parent.is_dir():
            continue
        for p in sorted(parent.iterdir()):
            if not (p.is_dir() and p.name.startswith(".")):
                continue
            if ".old-" in p.name:
                pair = parent / p.name[1:p.name.rindex(".old-")]
                if not pair.exists() and (p / MARKER).is_file():
                    try:
                        os.rename(p, pair)
                        continue
                    except OSError:
                        pass
                shutil.rmtree(p, ignore_errors=True)
            elif ".partial-" in p.name:
                shutil.rmtree(p, ignore_errors=True)

"""plotly.js for the HTML reports, read from the installed plotly package without importing it.

The bundle (``plotly/package_data/plotly.min.js``, 4.8 MB for plotly 7.2) is inlined into the
page gzip-compressed and base64-encoded (2.0 MB), and the page decompresses it with the
browser's own ``DecompressionStream`` before running it: inlined raw, plotly.js alone would use
up a 5 MB page.  Compressing takes ~0.1-0.5 s, so the encoded bundle is kept in a cache file
(``$XDG_CACHE_HOME/twoview/``, default ``~/.cache/twoview/``) keyed by plotly's version and the
bundle's size and time stamp, with a SHA-256 of its contents checked on every read; when the
cache cannot be written, the bundle is compressed for each report instead (slower, same page).
"""

import base64
import gzip
import hashlib
import importlib.util
import os
import tempfile
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from ..errors import OutputError

CACHE_MAGIC = "twoview-plotlyjs/1"


def bundle_path() -> Path:
    """The installed plotly.min.js (found by importlib, plotly itself is not imported).
    Raises OutputError when plotly is not installed."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise OutputError("the HTML report needs plotly (pip install plotly), or pass --no-html")
    path = Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise OutputError(f"plotly is installed without its plotly.min.js ({path}); reinstall "
                          "plotly, or pass --no-html")
    return path


def cache_dir() -> Path:
    """$XDG_CACHE_HOME/twoview, default ~/.cache/twoview."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "twoview"


def encode_bundle(js: bytes) -> str:
    """gzip (deterministic: mtime 0) then base64: the text the page decodes."""
    return base64.b64encode(gzip.compress(js, compresslevel=6, mtime=0)).decode("ascii")


def _key(path: Path) -> str:
    st = path.stat()
    try:
        version = metadata.version("plotly")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return f"{version}-{st.st_size}-{st.st_mtime_ns}"


def _read_cache(file: Path, key: str) -> str | None:
    try:
        head, _, payload = file.read_text("ascii").partition("\n")
    except (OSError, UnicodeDecodeError):
        return None
    want = f"{CACHE_MAGIC} {key} {hashlib.sha256(payload.encode('ascii')).hexdigest()}"
    return payload if head == want else None


def _write_cache(file: Path, key: str, payload: str) -> None:
    """Atomically (temp file + rename); a cache that cannot be written is skipped."""
    digest = hashlib.sha256(payload.encode("ascii")).hexdigest()
    tmp = None
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".plotlyjs-", dir=file.parent)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(f"{CACHE_MAGIC} {key} {digest}\n{payload}")
        os.replace(tmp, file)
    except OSError:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


@lru_cache(maxsize=1)
def _cached(path_str: str, key: str) -> str:
    path = Path(path_str)
    file = cache_dir() / f"plotly-{key}.min.js.gz.b64"
    payload = _read_cache(file, key)
    if payload is None:
        payload = encode_bundle(path.read_bytes())
        _write_cache(file, key, payload)
    return payload


def plotly_bundle() -> tuple[str, str]:
    """-> (plotly version, the gzip + base64 text of plotly.min.js).  Raises OutputError when
    plotly is missing or its bundle cannot be read."""
    path = bundle_path()
    try:
        key = _key(path)
        return key.split("-", 1)[0], _cached(str(path), key)
    except OSError as e:
        raise OutputError(f"cannot read {path}: {e.strerror or e}; pass --no-html") from e

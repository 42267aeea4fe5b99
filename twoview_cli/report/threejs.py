"""three.js for the HTML reports' 3-D view: three.js core and its OrbitControls bundled into one
minified script (the global ``THREE``), vendored in the package
(``report/vendor/three-twoview.min.js``, 0.56 MB, MIT; the npm package, the entry file and the
build command: vendor/README.md), and the viewer that draws with it (``report/viewer.js``).

Both are inlined into the page as they are (page.py): no compression, no cache, nothing
fetched.  plotly.js drew the view before (1.75 MB, its 3-D view drawn at 3.2 s against the
< 2 s target: bench/README.md, ``bench_html.py``).
"""

import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from ..errors import OutputError

#: The vendored bundle: npm package, its version and revision, the files (vendor/README.md).
NPM_PACKAGE = "three"
VERSION = "0.187.0"
REVISION = "187"
BUNDLE = "three-twoview.min.js"
LICENSE = "LICENSE.three.js"
VIEWER = "viewer.js"


@dataclass(frozen=True)
class ViewerScripts:
    """What a page with 3-D scenes inlines: the three.js version, the bundle and the viewer
    (both JavaScript, safe inside a <script> element)."""

    version: str
    three: str
    viewer: str


def vendored(name: str):
    """A file of report/vendor/ (a Traversable; package data, see pyproject.toml)."""
    return resources.files(__package__).joinpath("vendor", name)


def header_version(js: str) -> str | None:
    """The npm version in the bundle's banner (``three.js rNNN (npm three@X.Y.Z)``)."""
    m = re.search(r"three\.js r(\d+) \(npm three@(\d+\.\d+\.\d+)\)", js[:300])
    return m.group(2) if m and m.group(2).split(".")[1] == m.group(1) else None


def _read(file, name: str) -> str:
    try:
        return file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise OutputError(f"twoview is installed without report/{name} ({e}); reinstall it, "
                          "or pass --no-html") from e


def _inline(js: str) -> str:
    return js.replace("</script", "<\\/script")


@lru_cache(maxsize=1)
def viewer_scripts() -> ViewerScripts:
    """The bundle and the viewer, read once per process.  Raises OutputError when the package
    was installed without them (or with another three.js)."""
    js = _read(vendored(BUNDLE), f"vendor/{BUNDLE}")
    if header_version(js) != VERSION:
        raise OutputError(f"report/vendor/{BUNDLE} is not three.js {VERSION}; reinstall "
                          "twoview, or pass --no-html")
    viewer = _read(resources.files(__package__).joinpath(VIEWER), VIEWER)
    return ViewerScripts(version=VERSION, three=_inline(js), viewer=_inline(viewer))

"""plotly.js for the HTML reports: the gl3d partial bundle of plotly.js, vendored in the package
(``report/vendor/plotly-gl3d.min.js``, 1.75 MB, MIT; where it comes from: vendor/README.md).

It has every trace the reports draw (scatter3d) and is inlined into the page as it is: no
plotly import, no compression, no cache.  The full plotly.min.js (4.8 MB) took the browser 1.8-2.8
times as long to evaluate (bench/README.md, ``bench_html.py``).
"""

import re
from functools import lru_cache
from importlib import resources

from ..errors import OutputError

#: The vendored bundle: npm package, its version, the file (vendor/README.md).
NPM_PACKAGE = "plotly.js-gl3d-dist-min"
VERSION = "4.1.1"
BUNDLE = "plotly-gl3d.min.js"
LICENSE = "LICENSE.plotly.js"


def vendored(name: str):
    """A file of report/vendor/ (a Traversable; package data, see pyproject.toml)."""
    return resources.files(__package__).joinpath("vendor", name)


def header_version(js: str) -> str | None:
    """The version in the bundle's licence header (``plotly.js (gl3d - minified) vX.Y.Z``)."""
    m = re.search(r"plotly\.js \(gl3d - minified\) v(\d+\.\d+\.\d+)", js[:300])
    return m.group(1) if m else None


@lru_cache(maxsize=1)
def plotly_bundle() -> tuple[str, str]:
    """-> (plotly.js version, the bundle's JavaScript, safe inside a <script> element).
    Raises OutputError when the package was installed without it (or with another one)."""
    try:
        js = vendored(BUNDLE).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise OutputError(f"twoview is installed without report/vendor/{BUNDLE} ({e}); "
                          "reinstall it, or pass --no-html") from e
    if header_version(js) != VERSION:
        raise OutputError(f"report/vendor/{BUNDLE} is not plotly.js {VERSION} (gl3d); reinstall "
                          "twoview, or pass --no-html")
    return VERSION, js.replace("</script", "<\\/script")

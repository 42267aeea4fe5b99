"""Headless Chromium (Debian's package) driven by Playwright, for the HTML report tests.

Never ``playwright install``: the browser is /usr/bin/chromium (``make setup`` installs it).  A
missing browser or Playwright fails the test with what to install; it is never skipped.
"""

import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path(os.environ.get("TWOVIEW_CHROMIUM", "/usr/bin/chromium"))
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Generous: the test machine may be loaded; a timeout is a failure, never a timing check.
RENDER_TIMEOUT_MS = 180_000
#: TWOVIEW_SCREENSHOTS=docs writes the README's screenshots there (normal runs write nothing).
SCREENSHOTS = os.environ.get("TWOVIEW_SCREENSHOTS")


def launch(playwright):
    """The Chromium browser; pytest.fail (not skip) when it is missing."""
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: the browser tests need Debian's chromium "
                    "(apt-get install -y chromium, which `make setup` does)", pytrace=False)
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)


def start():
    """-> (playwright context manager, browser); fails clearly without Playwright."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("Playwright is missing: pip install -e '.[test]' (playwright, Python)",
                    pytrace=False)
    pw = sync_playwright().start()
    return pw, launch(pw)


@dataclass
class Loaded:
    """A page after load, with what it logged and requested meanwhile."""

    page: object
    errors: list = field(default_factory=list)
    requests: list = field(default_factory=list)


def open_page(browser, path: Path, wait_scenes: bool) -> Loaded:
    """Load file://path in a fresh page, recording console errors, page errors and requests;
    with wait_scenes, wait until every 3-D scene is drawn (body[data-scenes=rendered])."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    got = Loaded(page)
    page.on("console", lambda m: got.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: got.errors.append(str(e)))
    page.on("request", lambda r: got.requests.append(r.url))
    page.goto(path.resolve().as_uri(), wait_until="load", timeout=RENDER_TIMEOUT_MS)
    if wait_scenes:
        page.wait_for_function("document.body.dataset.scenes === 'rendered' || "
                               "window.__twoviewFailed === true", timeout=RENDER_TIMEOUT_MS)
    return got


def pixels(png: bytes) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def packed_colours(png: bytes) -> np.ndarray:
    """Each pixel's colour as one integer r * 2^16 + g * 2^8 + b (N,): sorts like the (r, g, b)
    rows, and np.unique on it is ~100x faster than on rows (axis=0)."""
    a = pixels(png).reshape(-1, 3).astype(np.int32)
    return (a[:, 0] << 16) | (a[:, 1] << 8) | a[:, 2]


def drawn_fraction(png: bytes) -> float:
    """The fraction of pixels that differ from the most common colour (the background)."""
    k = packed_colours(png)
    colours, counts = np.unique(k, return_counts=True)
    return float(np.mean(k != colours[np.argmax(counts)]))


def distinct_colours(png: bytes) -> int:
    return len(np.unique(packed_colours(png)))


def broken_images(page) -> list[str]:
    """The src (first 60 characters) of every <img> that did not decode."""
    return page.evaluate("[...document.images].filter(i => !(i.complete && i.naturalWidth > 0))"
                         ".map(i => i.src.slice(0, 60))")


def missing_links(page, folder: Path) -> list[str]:
    """Every <a href> that is not a file next to the page (relative links only)."""
    from urllib.parse import unquote
    hrefs = page.evaluate("[...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'))")
    return [h for h in hrefs if "://" in h or not (folder / unquote(h)).is_file()]


def save_screenshot(page, name: str, selector: str | None = None) -> None:
    """Write a screenshot (the viewport, or the element ``selector``) to
    $TWOVIEW_SCREENSHOTS/name when that is set."""
    if SCREENSHOTS:
        Path(SCREENSHOTS).mkdir(parents=True, exist_ok=True)
        if selector is None:
            page.evaluate("window.scrollTo(0, 0)")          # the top of the page
            page.screenshot(path=str(Path(SCREENSHOTS) / name))
        else:
            page.locator(selector).first.screenshot(path=str(Path(SCREENSHOTS) / name))

"""The pieces every HTML report is made of: the page skeleton (style, scripts), escaped text,
data URIs, key/value tables, and the 3-D scenes (three.js and viewer.js inlined once, three.js
run after the first paint: threejs.py).  Plain string templates, every value escaped."""

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence

from .scene3d import SceneView
from .threejs import ViewerScripts

STYLE = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1200px;
padding:1em 2em;color:#222}
h1{font-size:1.5em;margin:.2em 0}h2{font-size:1.2em;margin:1.4em 0 .4em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.4em 0}td,th{border:1px solid #ddd;padding:.2em .5em;
text-align:left;vertical-align:top}th{background:#f3f3f3}td.num{text-align:right;
font-variant-numeric:tabular-nums}.note{color:#555;font-size:.92em}.badge{padding:.1em .5em;
border-radius:.3em;font-weight:600}.good{background:#d9f2d9}.bad{background:#f9d6d5}
.warn{background:#fbe8c8}img.flow{max-width:100%;border:1px solid #ccc}.scene{width:100%;
height:640px;border:1px solid #ccc;position:relative;overflow:hidden}.scene canvas{display:block}
.legend{position:absolute;top:.4em;left:.4em;background:#fffd;padding:.2em .5em;font-size:13px;
border:1px solid #ddd}.legend label{display:block;cursor:pointer}table.sortable th{cursor:pointer}table.sortable th:after{
content:" \\2195";color:#999}tr.failed td{background:#fdecec}
#pairs{font-size:13px}#pairs td:nth-child(6){max-width:22em}tr.degenerate td{background:#fff3e0}
.scene:empty:before{content:"Drawing the 3-D view\\2026";display:block;padding:1em;color:#777}
.swatch{display:inline-block;width:.9em;height:.9em;margin-right:.3em;vertical-align:-.1em}
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:12px}
"""

#: Click a header to sort by that column (numbers as numbers, blanks last).
SORT_SCRIPT = """
document.querySelectorAll("table.sortable").forEach(t => t.tHead.querySelectorAll("th")
  .forEach((th, i) => th.addEventListener("click", () => {
    const body = t.tBodies[0], up = th.dataset.dir !== "asc";
    t.tHead.querySelectorAll("th").forEach(h => delete h.dataset.dir);
    th.dataset.dir = up ? "asc" : "desc";
    const key = r => { const c = r.cells[i], v = c.dataset.v ?? c.textContent.trim();
                       return v === "" ? null : (isNaN(Number(v)) ? v : Number(v)); };
    const rows = [...body.rows].sort((a, b) => {
      const x = key(a), y = key(b);
      if (x === null || y === null) return (x === null) - (y === null);
      if (typeof x !== typeof y) return typeof x === "number" ? -1 : 1;
      return (x < y ? -1 : x > y ? 1 : 0) * (up ? 1 : -1); });
    rows.forEach(r => body.appendChild(r)); })));
"""


def esc(v) -> str:
    return html.escape(str(v), quote=True)


def data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def script_json(obj) -> str:
    """JSON safe inside a <script> element (no ``</`` to end it early)."""
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")


def fmt(v, digits: int = 6) -> str:
    """A value for a table cell: floats to ``digits`` significant digits, None as an en dash."""
    if v is None:
        return "\u2013"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else str(v)
    if isinstance(v, Sequence) and not isinstance(v, str):
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return "[" + ", ".join(fmt(float(x), digits) for x in v) + "]"
        return "[" + "; ".join(fmt(x, digits) for x in v) + "]"
    return str(v)


def kv_table(d: Mapping, skip: Sequence[str] = ()) -> str:
    """A two-column table of a dict; nested dicts become nested tables."""
    rows = []
    for k, v in d.items():
        if k in skip:
            continue
        cell = kv_table(v) if isinstance(v, Mapping) else esc(fmt(v))
        rows.append(f"<tr><th>{esc(str(k).replace('_', ' '))}</th><td>{cell}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def scene_block(fig: SceneView, fig_id: str, what: str = "points") -> str:
    """A .scene div, its view as JSON (viewer.js draws it), and the note on subsampling."""
    note = (f"Showing {fig.shown} of {fig.total} {what}: subsampled for the view (every point is "
            "in points.ply)." if fig.shown < fig.total else f"All {fig.total} {what} shown.")
    return (f'<div class="scene" id="{fig_id}-div" data-figure="{fig_id}"></div>'
            f'<p class="note">{esc(note)} Drag to rotate, right-drag to pan, scroll to zoom, '
            f'double-click to return to the first view; untick a legend entry to hide it.</p>'
            f'<script type="application/json" id="{fig_id}">{script_json(fig.view)}</script>')


def page(title: str, body: str, viewer: ViewerScripts | None = None) -> str:
    """The whole document.  viewer: three.js and the viewer (threejs.viewer_scripts) when the
    body has scenes: three.js inert text until viewer.js runs it after the first paint."""
    lib = "" if viewer is None else (
        f'<script type="text/plain" id="three-js" data-version="{esc(viewer.version)}">'
        f"{viewer.three}</script><script>{viewer.viewer}</script>")
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<link rel="icon" href="data:,"><title>{esc(title)}</title>'
            f"<style>{STYLE}</style></head><body>{body}"
            f"{lib}<script>{SORT_SCRIPT}</script></body></html>\n")

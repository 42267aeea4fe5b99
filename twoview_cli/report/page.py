"""The pieces every HTML report is made of: the page skeleton (style, scripts), escaped text,
data URIs, key/value tables, and the 3-D scenes (plotly.js inlined once, run after the first
paint: plotlyjs.py).  Plain string templates, every value escaped."""

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence

from .scene3d import SceneFigure

STYLE = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1200px;
padding:1em 2em;color:#222}
h1{font-size:1.5em;margin:.2em 0}h2{font-size:1.2em;margin:1.4em 0 .4em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.4em 0}td,th{border:1px solid #ddd;padding:.2em .5em;
text-align:left;vertical-align:top}th{background:#f3f3f3}td.num{text-align:right;
font-variant-numeric:tabular-nums}.note{color:#555;font-size:.92em}.badge{padding:.1em .5em;
border-radius:.3em;font-weight:600}.good{background:#d9f2d9}.bad{background:#f9d6d5}
.warn{background:#fbe8c8}img.flow{max-width:100%;border:1px solid #ccc}.scene{width:100%;
height:640px;border:1px solid #ccc}table.sortable th{cursor:pointer}table.sortable th:after{
content:" \\2195";color:#999}tr.failed td{background:#fdecec}
#pairs{font-size:13px}#pairs td:nth-child(6){max-width:22em}tr.degenerate td{background:#fff3e0}
.scene:empty:before{content:"Drawing the 3-D view\\2026";display:block;padding:1em;color:#777}
.swatch{display:inline-block;width:.9em;height:.9em;margin-right:.3em;vertical-align:-.1em}
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:12px}
"""

#: After the first paint with the tables (the load event, then the next frame), runs the
#: inlined plotly.js (inert text until then, so that it delays neither the load event nor the
#: first paint) and draws every .scene from its JSON script.  The marks: bench/bench_html.py.
SCENE_SCRIPT = """
(function () {
  const scenes = document.querySelectorAll(".scene");
  if (!scenes.length) return;
  async function draw() {
    performance.mark("twoview-start");
    const s = document.createElement("script");
    s.textContent = document.getElementById("plotly-js").textContent;
    document.head.appendChild(s);
    performance.mark("twoview-plotly");
    for (const el of scenes) {
      const fig = JSON.parse(document.getElementById(el.dataset.figure).textContent);
      await Plotly.newPlot(el, fig.data, fig.layout, {responsive: true, displaylogo: false});
      el.dataset.rendered = "1";
    }
    performance.mark("twoview-rendered");
    document.body.dataset.scenes = "rendered";
  }
  const fail = e => { window.__twoviewFailed = true;
                      console.error("twoview: the 3-D view failed: " + e); };
  const later = () => requestAnimationFrame(() => setTimeout(() => draw().catch(fail), 0));
  if (document.readyState === "complete") later(); else window.addEventListener("load", later);
})();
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


def scene_block(fig: SceneFigure, fig_id: str, what: str = "points") -> str:
    """A .scene div, its figure as JSON, and the note on subsampling."""
    note = (f"Showing {fig.shown} of {fig.total} {what}: subsampled for the view (every point is "
            "in points.ply)." if fig.shown < fig.total else f"All {fig.total} {what} shown.")
    return (f'<div class="scene" id="{fig_id}-div" data-figure="{fig_id}"></div>'
            f'<p class="note">{esc(note)} Drag to rotate, scroll to zoom; click a legend entry to '
            f'hide it.</p><script type="application/json" id="{fig_id}">'
            f'{script_json({"data": fig.data, "layout": fig.layout})}</script>')


def page(title: str, body: str, plotly: tuple[str, str] | None = None) -> str:
    """The whole document.  plotly: (version, plotly.js) when the body has scenes
    (plotlyjs.plotly_bundle)."""
    lib = "" if plotly is None else (
        f'<script type="text/plain" id="plotly-js" data-version="{esc(plotly[0])}">'
        f"{plotly[1]}</script><script>{SCENE_SCRIPT}</script>")
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<link rel="icon" href="data:,"><title>{esc(title)}</title>'
            f"<style>{STYLE}</style></head><body>{body}"
            f"{lib}<script>{SORT_SCRIPT}</script></body></html>\n")

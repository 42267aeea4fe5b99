"""The batch's report.html (beside summary.json): the counts, the summary plot (closure
included), the sortable table with one row per pair (failed pairs in place, with their reasons)
and each pair's flow thumbnail linking to its own report.html, and each folder's reconstruction
in 3-D when it has one (model.py).  Thumbnails and plots are embedded; links are relative."""

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from urllib.parse import quote

from .page import data_uri, esc, fmt, kv_table, page, scene_block

#: Thumbnail width in pixels (JPEG, embedded).
THUMB_WIDTH = 160
#: (column key, header, significant digits) of the pair table.
PAIR_COLUMNS = [("folder", "folder", 0), ("image1", "image 1", 0), ("image2", "image 2", 0),
                ("status", "status", 0), ("error", "reason", 0),
                ("configuration", "configuration", 0),
                ("used", "used", 0), ("rotation_angle_deg", "rotation (deg)", 6),
                ("rotation_std_deg", "R std (deg)", 3), ("translation_std_deg", "T std (deg)", 3),
                ("rotation_error_deg", "R error (deg)", 3),
                ("translation_error_deg", "T error (deg)", 3),
                ("image_error_px", "image error (px)", 3),
                ("crosscheck_disagrees", "cross-check disagrees", 0), ("time_s", "time (s)", 3)]


def thumbnail(flow_png: Path, width: int = THUMB_WIDTH) -> bytes | None:
    """A JPEG of flow.png scaled to ``width`` pixels, or None when it cannot be read."""
    import cv2
    img = cv2.imread(str(flow_png), cv2.IMREAD_COLOR)
    if img is None:
        return None
    h = max(1, round(img.shape[0] * width / img.shape[1]))
    ok, jpg = cv2.imencode(".jpg", cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA),
                           [cv2.IMWRITE_JPEG_QUALITY, 80])
    return jpg.tobytes() if ok else None


def _link(out: Path, target: Path) -> str:
    """A relative URL from the batch's folder to target (percent-encoded)."""
    return quote(Path(os.path.relpath(target, out)).as_posix())


def _cell(v, digits: int) -> str:
    num = isinstance(v, (int, float)) and not isinstance(v, bool)
    text = fmt(v, digits) if digits else fmt(v)
    sort = f' data-v="{esc(v)}"' if num else ""
    return f"<td{' class=num' if num else ''}{sort}>{esc(text)}</td>"


def pair_row(row: Mapping, out: Path) -> str:
    """One table row: the thumbnail (linking to the pair's report.html when it exists, and only
    for a pair that was processed), then PAIR_COLUMNS."""
    pair_dir = Path(row["out_dir"])
    thumb = ""
    if row["status"] != "failed":
        jpg = thumbnail(pair_dir / "flow.png")
        img = ("" if jpg is None else
               f'<img alt="flow" width="{THUMB_WIDTH}" src="{data_uri(jpg, "image/jpeg")}">')
        page_file = pair_dir / "report.html"
        thumb = (f'<a href="{_link(out, page_file)}">{img or "report"}</a>'
                 if page_file.is_file() else img)
    cells = "".join(_cell(row.get(k), d) for k, _, d in PAIR_COLUMNS)
    return f'<tr class="{esc(row["status"])}"><td>{thumb}</td>{cells}</tr>'


def pair_table(rows: Sequence[Mapping], out: Path) -> str:
    head = "".join(f"<th>{esc(h)}</th>" for _, h, _ in PAIR_COLUMNS)
    body = "".join(pair_row(r, out) for r in rows)
    return (f'<table class="sortable" id="pairs"><thead><tr><th>flow</th>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def triplet_table(rows: Sequence[Mapping]) -> str:
    """The closure triplets: every column that any triplet fills."""
    keys = [k for k in rows[0] if any(r.get(k) is not None for r in rows)]
    head = "".join(f"<th>{esc(k.replace('_', ' '))}</th>" for k in keys)
    body = "".join("<tr>" + "".join(_cell(r.get(k), 4) for k in keys) + "</tr>" for r in rows)
    return f'<table class="sortable" id="triplets"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _models(rows: Sequence[Mapping]) -> list[tuple[str, object]]:
    """(folder, SceneView or the reason it cannot be read) of every folder with a
    reconstruction/ (model.read_model)."""
    from ..errors import InputError
    from .model import read_model
    seen, out = set(), []
    for r in rows:
        folder = Path(r["out_dir"]).parent
        if folder in seen:
            continue
        seen.add(folder)
        try:
            fig = read_model(folder)
        except InputError as e:
            fig = str(e)
        if fig is not None:
            out.append((r["folder"], fig))
    return out


def batch_html(out: str | Path, pair_rows: Sequence[Mapping], triplet_rows: Sequence[Mapping],
               stats: Mapping, meta: Mapping, plots: Mapping[str, bytes]) -> str:
    """report.html of a batch in ``out``.  pair_rows / triplet_rows: summary.json's rows (the
    pairs' PairSummary.columns(), the triplets'); stats, meta: summary.json's; plots:
    {title: PNG bytes} (summary.png).  Reads each pair's flow.png for its thumbnail and each
    folder's reconstruction/ (cameras.json, points.ply); three.js is inlined only when there is
    a model to draw."""
    out = Path(out)
    models = _models(pair_rows)
    viewer = None
    if any(not isinstance(f, str) for _, f in models):
        from .threejs import viewer_scripts
        viewer = viewer_scripts()
    imgs = "".join(f'<figure><img class="flow" alt="{esc(t)}" src="{data_uri(p, "image/png")}">'
                   f"<figcaption>{esc(t)}</figcaption></figure>" for t, p in plots.items())
    scenes = "".join(f"<h3>{esc(folder)}</h3>" + (
        f'<p class="badge bad">{esc(fig)}</p>' if isinstance(fig, str)
        else scene_block(fig, f"model-{i}", "points")) for i, (folder, fig) in enumerate(models))
    n = stats.get("pairs", len(pair_rows))
    keys = ("ok", "degenerate", "failed", "resumed")
    counts = ", ".join(f"{stats[k]} {k}" for k in keys if k in stats)
    rest = {k: v for k, v in stats.items() if k not in (*keys, "pairs")}
    body = (f"<h1>twoview batch: {n} pairs</h1>"
            f"<p class=note>{esc(', '.join(map(str, meta.get('folders', []))))}; pairs "
            f"{esc(meta.get('pairs', ''))}. Click a column header to sort; click a thumbnail for "
            "the pair's own report.</p>"
            f"<p>{esc(counts)}</p>"
            f"<h2>Pairs</h2>{pair_table(pair_rows, out)}"
            + (f"<h2>Statistics</h2>{kv_table(rest)}" if rest else "")
            + (f"<h2>Closure triplets</h2>{triplet_table(triplet_rows)}" if triplet_rows else "")
            + f"<h2>Plots</h2>{imgs}"
            + (f"<h2>Reconstruction in 3-D</h2><p class=note>Every camera (the first red) and "
               f"the merged cloud, world coordinates of the model.</p>{scenes}" if scenes else "")
            + f"<details><summary>options</summary>{kv_table(meta.get('options') or {})}</details>")
    return page(f"twoview batch ({n} pairs)", body, viewer)

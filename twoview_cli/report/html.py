"""The run's report.html: one self-contained page (nothing fetched) with the Table I report and
its estimated errors and verdict, the flow overlay and its legend, the configuration evidence,
the cross-check, and the points, both cameras and the baseline in 3-D (three.js, inlined)."""

from collections.abc import Sequence

import numpy as np

from .page import data_uri, esc, fmt, kv_table, page, scene_block
from .scene3d import CAMERA_COLOURS, CameraView, scene_view
from .threejs import ViewerScripts


def pair_cameras(report: dict) -> list[CameraView]:
    """Camera 1 (the world: R = I, t = 0) and camera 2 (cam_from_world = (R, T), T the unit
    direction, zero when it vanishes) from a ``twoview.report/1`` dict."""
    m = report["motion"]
    t = np.zeros(3) if m["translation_direction"] is None else np.array(m["translation_direction"])
    poses = [(np.eye(3), np.zeros(3)), (np.array(m["R"], float), t)]
    return [CameraView(name=f"camera {i + 1}: {name}", R=R, t=tt,
                       K=np.array(c["camera_matrix"], float),
                       size=(int(c["image_width"]), int(c["image_height"])),
                       colour=CAMERA_COLOURS[i])
            for i, ((R, tt), c, name) in enumerate(zip(poses, report["calibration"],
                                                        _names(report["images"])))]


def _names(images: Sequence[str]) -> list[str]:
    return [str(p).replace("\\", "/").rsplit("/", 1)[-1] for p in images]


def _row(name: str, value: str, std: str = "", note: str = "") -> str:
    return (f"<tr><th>{esc(name)}</th><td class=num>{esc(value)}</td><td class=num>{esc(std)}</td>"
            f"<td>{esc(note)}</td></tr>")


def _deg(v) -> str:
    return "" if v is None else f"{v:.4f} deg"


def _rel(v) -> str:
    return "" if v is None else f"{v:.2e} relative"


def motion_table(report: dict) -> str:
    """Table I of Weng et al. 1989 with the Section III estimated errors beside each value."""
    m, e, ie = report["motion"], report["estimated_errors"], report["image_error"]
    t = m["translation_direction"]
    rows = [_row("translation direction T", fmt(t, 6) if t is not None else "T ~ 0 (vanishes)",
                 _deg(e["translation_direction_std_deg"]), _rel(e["T_rel"])),
            _row("rotation axis", fmt(m["rotation_axis"], 6)),
            _row("rotation angle", f"{m['rotation_angle_deg']:.6f} deg",
                 _deg(e["rotation_angle_std_deg"])),
            _row("rotation R (whole)", "", _deg(e["rotation_std_deg"]), _rel(e["R_rel"])),
            _row("essential matrix E", "", _rel(e["E_rel"]),
                 "" if e["eigenvalue_ratio"] is None else f"lambda1/lambda2 {e['eigenvalue_ratio']:.3f}")]
    if ie["focal_units"] is not None:
        rows.append(_row("image error", f"{ie['focal_units']:.6f} focal units",
                         f"{ie['pixels']:.3f} px", f"pixel width {ie['pixel_width_focal_units']:.6f}"))
    rows.append(_row("image noise sigma", f"{e['sigma_px']:.3f} px",
                     f"variance x {e['correlation_inflation']:.2f}", e["sigma_source"]))
    if (b := e.get("block_check")) is not None:
        t = "" if b["translation_ratio"] is None else f", T {b['translation_ratio']:.2f}"
        rows.append(_row(f"block check ({b['blocks']} spatial blocks)",
                         f"std x R {b['rotation_ratio']:.2f}{t} of the model's",
                         "within" if b["widening"] == 1.0 else f"bars widened x{b['widening'] ** 0.5:.2f}",
                         f"limit R {b['rotation_limit']:.2f}"))
    for k, v in (e["shares"] or {}).items():
        if v is not None:
            rows.append(_row(f"share: {k.replace('_', ' ')}", "", _deg(v["rotation_std_deg"]),
                             f"T {_deg(v['translation_direction_std_deg']) or 'n/a'}"))
    lin = m["linear"]
    if lin is not None:
        rows.append(_row("linear (Sec. II) minus refined",
                         f"R {lin['rotation_diff_to_refined_deg']:.4f} deg" + (
                             "" if lin["translation_diff_to_refined_deg"] is None
                             else f", T {lin['translation_diff_to_refined_deg']:.4f} deg"),
                         "" if lin["rotation_std_deg"] is None else
                         f"its std R {_deg(lin['rotation_std_deg'])}",
                         "" if lin["determined"] else "not determined by this configuration"))
    head = ("<table><thead><tr><th>quantity</th><th>estimate</th><th>estimated error (std)</th>"
            "<th></th></tr></thead><tbody>")
    return head + "".join(rows) + "</tbody></table>"


def verdict(report: dict) -> str:
    """The verdict badge: degenerate or well conditioned (needs an error estimate)."""
    e = report["estimated_errors"]
    if e["R_rel"] is None:
        return '<span class="badge warn">no error estimate for this algorithm</span>'
    if e["degenerate"]:
        return '<span class="badge bad">DEGENERATE or nearly degenerate</span>'
    if (report.get("crosscheck") or {}).get("disagrees"):
        return '<span class="badge bad">well conditioned, but the cross-check DISAGREES</span>'
    return '<span class="badge good">well conditioned</span>'


def crosscheck_block(report: dict) -> str:
    x = report["crosscheck"]
    if x is None:
        return "<p>No cross-check (--no-crosscheck).</p>"
    badge = ('<span class="badge bad">DISAGREES</span>' if x.get("disagrees")
             else '<span class="badge good">agrees</span>')
    return f"<p>{badge}</p>{kv_table(x)}"


def flow_block(report: dict, flow_png: bytes) -> str:
    """The overlay (its legend is drawn into the picture) and the same counts as a list."""
    from ..export import CLASSES, OKABE_ITO
    c = report["correspondences"]
    counts = {"used": c["used"], **c["rejected"]}
    items = "".join(
        f'<li><span class="swatch" style="background:rgb{OKABE_ITO[colour]}"></span>'
        f"{esc(label)}: {counts.get(k, 0)}</li>" for k, (label, colour) in CLASSES.items()
        if k in counts)
    return (f'<img class="flow" alt="flow overlay" src="{data_uri(flow_png, "image/png")}">'
            f"<p class=note>{c['sampled']} samples over image 1 (dots), arrows from x1 to x2 "
            f"(thinned where they would overlap).</p><ul>{items}</ul>")


def run_html(report: dict, flow_png: bytes, points: np.ndarray | None,
             colours: np.ndarray | None, viewer: ViewerScripts) -> str:
    """report.html of one pair.  report: the ``twoview.report/1`` dict (outputs filled);
    flow_png: flow.png's bytes; points (N, 3) in camera-1 coordinates (baseline 1) with
    colours (N, 3) uint8, or None; viewer: threejs.viewer_scripts()."""
    from . import format_text, to_json
    from ..configuration import describe
    a, b = _names(report["images"])
    fig = scene_view(pair_cameras(report), points, colours)
    conf = report["configuration"]
    warnings = "".join(f'<li class="badge warn">{esc(w)}</li>' for w in report["warnings"])
    body = (f"<h1>twoview: {esc(a)} &rarr; {esc(b)}</h1>"
            f'<p class=note>{esc(report["images"][0])} &rarr; {esc(report["images"][1])}; '
            f'twoview {esc(report["versions"]["twoview"])}; algorithm {esc(report["motion"]["algorithm"])}'
            f' (rotation {esc(report["motion"]["rotation_method"])}); {esc(report["motion"]["convention"])}.</p>'
            + (f"<ul>{warnings}</ul>" if warnings else "")
            + f"<h2>Motion and estimated errors (Table I)</h2><p>Verdict: {verdict(report)}</p>"
            + motion_table(report)
            + f"<h2>Flow and correspondences</h2>{flow_block(report, flow_png)}"
            + "<h2>Configuration evidence</h2>"
            + ("<p>Not decided (--configuration general).</p>" if conf is None else
               f"<p>{esc(describe(conf))}</p>{kv_table(conf)}")
            + f"<h2>Cross-check</h2>{crosscheck_block(report)}"
            + "<h2>Points and cameras in 3-D</h2><p class=note>Camera-1 coordinates, in units "
              "of the baseline (|T| = 1); camera 1 red, camera 2 green, the baseline dashed.</p>"
            + scene_block(fig, "pair-scene")
            + f"<h2>The text report</h2><pre>{esc(format_text(report))}</pre>"
            + f"<details><summary>report.json</summary><pre>{esc(to_json(report))}</pre></details>")
    return page(f"twoview {a} -> {b}", body, viewer)

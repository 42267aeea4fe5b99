"""Scale hinges: a camera whose removal splits a model's co-visibility graph.

Two parts of a model are held at one scale only by 3-D points that cameras of both parts see.
When every point seen by a part A is seen, outside A, by one camera h alone (an articulation
point of the graph whose edges join cameras sharing at least MIN_SHARED points), A and its
points can be scaled about h's centre without changing one reprojection: whatever scale the
mapper gave A is arbitrary, and so are its camera centres.  Measured (bench/README.md,
"Scale hinges"): the turntable box, GLOMAP's global mapper, the first three views tied to the
rest through one view, their baselines 19x the others', centres 105 % of the camera spread off
the ground truth at a reprojection error of 0.08 px; COLMAP's incremental mapper, which
registers a view only through points it already has, left those views out.

split_hinges cuts a model at each hinge: the part with the most images keeps the hinge camera,
every other part becomes a model of its own (without it), so each is in one scale.  O(n (n +
e)) for n images and e co-visible pairs.
"""

from collections import Counter

#: Points two cameras must share for their edge to tie their scales (COLMAP's own minimum
#: of two-view inliers).
MIN_SHARED = 15


def covisibility(rec) -> dict[int, set[int]]:
    """{image id: ids of the registered images sharing at least MIN_SHARED 3-D points}."""
    shared = Counter()
    for p in rec.points3D.values():
        ims = sorted({el.image_id for el in p.track.elements})
        shared.update((a, b) for k, a in enumerate(ims) for b in ims[k + 1:])
    graph = {i: set() for i in rec.reg_image_ids()}
    for (a, b), n in shared.items():
        if n >= MIN_SHARED and a in graph and b in graph:
            graph[a].add(b)
            graph[b].add(a)
    return graph


def _components(graph: dict[int, set[int]], without: int | None = None) -> list[set[int]]:
    left, out = set(graph) - {without}, []
    while left:
        comp, todo = set(), [left.pop()]
        while todo:
            v = todo.pop()
            comp.add(v)
            step = graph[v] & left
            left -= step
            todo += step
        out.append(comp)
    return sorted(out, key=len, reverse=True)


def _keep_only(rec, ids: set[int]):
    """A copy of rec with every registered image outside ids deregistered."""
    import pycolmap
    out = pycolmap.Reconstruction(rec)
    for i in list(out.reg_image_ids()):
        if i not in ids:
            out.deregister_frame(out.image(i).frame_id)
    return out


def split_hinges(rec) -> tuple[list, list[dict]]:
    """rec cut at its hinges (module docstring) and where the co-visibility graph is not
    connected.  -> (models, largest first; [{"hinge": name or None, "parts": [[names]]}])."""
    graph = covisibility(rec)
    name = {i: rec.image(i).name for i in graph}
    parts = _components(graph)
    hinge = None
    if len(parts) == 1:
        for h in graph:
            cut = _components(graph, without=h)
            if len(cut) > 1:
                hinge, parts = h, cut
                parts[0] = parts[0] | {h}
                break
    if len(parts) == 1:
        return [rec], []
    note = {"hinge": None if hinge is None else name[hinge],
            "parts": [sorted(name[i] for i in p) for p in parts]}
    models, notes = [], [note]
    for p in parts:
        m, more = split_hinges(_keep_only(rec, p))
        models += m
        notes += more
    return sorted(models, key=lambda r: -r.num_reg_images()), notes

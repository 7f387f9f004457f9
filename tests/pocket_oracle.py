"""Random pocket scenes and an oracle independent of the planner (shapely free space, own visibility graph).

Shared by tests/test_pockets.py (a fixed-seed CI run) and bench/pockets.py (the long randomised run).
A pocket is a ring of overlapping obstacles (circles, rectangles, convex polygons or ellipses) around
the goal with a gap in a random direction (or none: a closed ring), two nested rings with independent
gaps, or a U shape opening in a random direction; the start is outside at a random bearing. Gaps are at
least `MIN_GAP` wider than twice the clearance, and neighbours in a ring overlap by at least a fifth of
their size, so the answer does not depend on how finely an arc is polygonised.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

KINDS = ("circle", "rectangle", "polygon", "ellipse")
SHAPES = ("ring", "closed", "nested", "u")
MIN_GAP = 0.6
SIZE = 40.0


def _obstacle(kind: str, center, size: float, yaw: float, rng) -> dict:
    cx, cy = float(center[0]), float(center[1])
    if kind == "circle":
        return {"type": "circle", "center": [cx, cy], "radius": size}
    if kind == "rectangle":
        return {
            "type": "rectangle",
            "center": [cx, cy],
            "size": [2.4 * size, 1.2 * size],
            "yaw": math.degrees(yaw),
        }
    if kind == "ellipse":
        return {
            "type": "ellipse",
            "center": [cx, cy],
            "axes": [1.3 * size, 0.8 * size],
            "yaw": math.degrees(yaw),
        }
    n = int(rng.integers(5, 9))
    ang = yaw + 2 * np.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / n
    pts = [[cx + size * math.cos(a), cy + size * math.sin(a)] for a in ang]
    return {"type": "polygon", "vertices": pts}


def _ring(
    kind: str, center, radius: float, size: float, gap_dir: float | None, clearance: float, rng
) -> list:
    """A ring of `kind` round center whose neighbours overlap; the elements near `gap_dir` removed."""
    reach = {"circle": 1.0, "rectangle": 1.2, "ellipse": 1.3, "polygon": 0.8}[
        kind
    ] * size  # half along the ring
    k = max(6, math.ceil(2 * math.pi * radius / (1.6 * reach)))
    angles = 2 * np.pi * np.arange(k) / k
    keep = np.ones(k, bool)
    if gap_dir is not None:
        # remove elements around gap_dir until the opening (chord between the kept neighbours minus their
        # reach and the clearance) is at least MIN_GAP
        order = np.argsort(np.abs((angles - gap_dir + np.pi) % (2 * np.pi) - np.pi))
        for m in range(1, k - 2):
            keep[:] = True
            keep[order[:m]] = False
            idx = np.flatnonzero(~keep)
            span = (len(idx) + 1) * 2 * np.pi / k
            chord = 2 * radius * math.sin(min(span, math.pi) / 2)
            if chord - 2 * 1.45 * size - 2 * clearance >= MIN_GAP:
                break
    out = []
    for a, kept in zip(angles, keep):
        if kept:
            c = (center[0] + radius * math.cos(a), center[1] + radius * math.sin(a))
            out.append(_obstacle(kind, c, size, a + math.pi / 2, rng))
    return out


def _u(center, width: float, depth: float, thick: float, opening: float) -> list:
    """Three rectangles: the bottom behind center, two arms reaching towards `opening`."""
    c, s = math.cos(opening), math.sin(opening)
    out = []
    for lx, ly, sx, sy in (
        (-depth / 2, 0.0, thick, width + thick),
        (0.0, width / 2, depth, thick),
        (0.0, -width / 2, depth, thick),
    ):
        x, y = center[0] + lx * c - ly * s, center[1] + lx * s + ly * c
        out.append({"type": "rectangle", "center": [x, y], "size": [sx, sy], "yaw": math.degrees(opening)})
    return out


def pocket_scene(seed: int, shape: str | None = None, kind: str | None = None) -> tuple[dict, bool]:
    """A random pocket scene (the scene format's dict) and whether a path exists by construction."""
    rng = np.random.default_rng(seed)
    shape = shape or SHAPES[int(rng.integers(len(SHAPES)))]
    kind = kind or KINDS[int(rng.integers(len(KINDS)))]
    clearance = float(rng.choice([0.0, 0.2, 0.5]))
    center = (SIZE / 2 + rng.uniform(-2, 2), SIZE / 2 + rng.uniform(-2, 2))
    size = float(rng.uniform(0.8, 1.5))
    goal = [center[0] + rng.uniform(-1, 1), center[1] + rng.uniform(-1, 1)]
    if shape == "u":
        width, depth = rng.uniform(5, 9), rng.uniform(5, 10)
        obstacles = _u(center, width, depth, 1.0, float(rng.uniform(0, 2 * np.pi)))
        goal = [center[0], center[1]]
        outer = max(width, depth)
        reachable = True
    elif shape == "nested":
        r1 = float(rng.uniform(3.5, 5))
        r2 = r1 + 2.6 * 1.3 * size + 2 * clearance + rng.uniform(1.5, 3)
        obstacles = _ring(kind, center, r1, size, float(rng.uniform(0, 2 * np.pi)), clearance, rng)
        obstacles += _ring(kind, center, r2, size, float(rng.uniform(0, 2 * np.pi)), clearance, rng)
        outer = r2 + 1.5 * size
        reachable = True
    else:
        r = float(rng.uniform(4, 8))
        gap = None if shape == "closed" else float(rng.uniform(0, 2 * np.pi))
        obstacles = _ring(kind, center, r, size, gap, clearance, rng)
        outer = r + 1.5 * size
        reachable = shape != "closed"
    bearing = rng.uniform(0, 2 * np.pi)
    far = outer + 2 * clearance + rng.uniform(2, 5)
    start = [center[0] + far * math.cos(bearing), center[1] + far * math.sin(bearing)]
    start = [min(max(v, 0.5), SIZE - 0.5) for v in start]
    scene = {
        "format": 1,
        "dim": 2,
        "bounds": {"min": [0, 0], "max": [SIZE, SIZE]},
        "start": start,
        "goal": goal,
        "vehicle": {"clearance": clearance},
        "obstacles": obstacles,
        "name": f"pocket-{shape}-{kind}-{seed}",
    }
    return scene, reachable


# ------------------------------------------------------------------ the oracle (shapely, no planner code)


def _grown(o: dict, c: float, quad: int = 16):
    from shapely import affinity
    from shapely.geometry import Point, Polygon, box

    if o["type"] == "circle":
        return Point(*o["center"]).buffer(o["radius"] + c, quad_segs=quad)
    if o["type"] == "ellipse":
        e = affinity.scale(Point(0, 0).buffer(1.0, quad_segs=quad), *o["axes"])
        e = affinity.translate(affinity.rotate(e, o["yaw"], origin=(0, 0)), *o["center"])
        return e.buffer(c, quad_segs=quad) if c > 0 else e
    if o["type"] == "rectangle":
        w, h = o["size"]
        r = affinity.rotate(box(-w / 2, -h / 2, w / 2, h / 2), o["yaw"], origin=(0, 0))
        poly = affinity.translate(r, *o["center"])
    else:
        poly = Polygon(o["vertices"])
    return poly.buffer(c, quad_segs=quad) if c > 0 else poly


def free_space(scene: dict):
    """The bounds minus the obstacles grown by the clearance (vertices on the true boundary)."""
    from shapely import union_all
    from shapely.geometry import box

    c = scene.get("vehicle", {}).get("clearance", 0.0)
    room = box(*scene["bounds"]["min"], *scene["bounds"]["max"])
    return room.difference(union_all([_grown(o, c) for o in scene["obstacles"]]))


def _part(free, p):
    from shapely.geometry import Point

    for part in getattr(free, "geoms", [free]):
        if part.covers(Point(*p)):
            return part
    return None


def connected(scene: dict) -> bool:
    free = free_space(scene)
    part = _part(free, scene["start"])
    from shapely.geometry import Point

    return part is not None and part.covers(Point(*scene["goal"]))


def shortest_length(scene: dict) -> float:
    """The shortest start-goal length in the free space (inf when separated): reflex vertices, Dijkstra."""
    import shapely
    from shapely.geometry.polygon import orient

    part = _part(free_space(scene), scene["start"])
    if part is None:
        return math.inf
    part = orient(part, 1.0)
    nodes = [np.array([scene["start"], scene["goal"]], float)]
    nb = [np.full((2, 2, 2), np.nan)]
    for ring in [part.exterior, *part.interiors]:
        r = np.asarray(ring.coords)[:-1]
        p, n = np.roll(r, 1, 0), np.roll(r, -1, 0)
        cross = (r - p)[:, 0] * (n - r)[:, 1] - (r - p)[:, 1] * (n - r)[:, 0]
        nodes.append(r[cross < 0])
        nb.append(np.stack([p, n], 1)[cross < 0])
    xy, around = np.vstack(nodes), np.vstack(nb)
    rel = around - xy[:, None, :]  # (m, 2 neighbours, 2)
    m = len(xy)
    shapely.prepare(part)
    found_i, found_j = [], []
    for i0 in range(0, m, 128):
        rows = slice(i0, min(m, i0 + 128))
        d = xy[None, :, :] - xy[rows, None, :]
        ok = np.ones(d.shape[:2], bool)
        for r in (rel[rows, None], rel[None]):
            s0 = d[..., 0] * r[..., 0, 1] - d[..., 1] * r[..., 0, 0]
            s1 = d[..., 0] * r[..., 1, 1] - d[..., 1] * r[..., 1, 0]
            ok &= ~(s0 * s1 < -1e-18) | np.isnan(s0)
        ok &= np.arange(m)[None, :] > np.arange(i0, rows.stop)[:, None]
        i, j = np.nonzero(ok)
        i = i + i0
        seen = shapely.covers(part, shapely.linestrings(np.stack([xy[i], xy[j]], 1)))
        found_i.append(i[seen])
        found_j.append(j[seen])
    i, j = np.concatenate(found_i), np.concatenate(found_j)
    w = np.hypot(*(xy[j] - xy[i]).T)
    adj: list[list] = [[] for _ in range(m)]
    for a, b, c in zip(i.tolist(), j.tolist(), w.tolist()):
        adj[a].append((b, c))
        adj[b].append((a, c))
    dist = [math.inf] * m
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            return d
        if d > dist[u]:
            continue
        for v, c in adj[u]:
            if d + c < dist[v]:
                dist[v] = d + c
                heapq.heappush(heap, (d + c, v))
    return math.inf

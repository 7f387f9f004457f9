"""Tightening a found path: shortcuts over vertices the straight line can skip.

A sub-goal path is already made of tangent points; what remains are
vertices the search needed on the way but the final path does not (a sub-goal
of an obstacle that a later segment passes anyway). Each pass drops a vertex
when the segment joining its neighbours is free; passes repeat until none
can be dropped.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def _sees(world, a: Array, b: Array) -> bool:
    """a -> b is free: fcl's capsule answers, in 2D after the exact entry test.

    Most tries fail (the chord past a hull vertex cuts into the obstacle it
    wraps). In 2D the exact entries of circles and polygons reject them for
    a fraction of an fcl query; in 3D the exact entry into a rounded edge, a
    rim or an ellipsoid costs more than fcl's capsule test (fig. 11's
    shortcut 1.15 -> 0.50 ms), so fcl alone answers. An accepted shortcut is
    always fcl's answer.
    """
    if world.dim == 3:
        return world.segment_free(a, b)
    return world.first_hit(a, b) is None and world.segment_free(a, b)


def shortcut(world, path: Array, max_passes: int = 8) -> Array:
    """Drop vertices whose neighbours see each other (clearance checked by `world`)."""
    path = np.asarray(path, float)
    return path[shortcut_indices(world, path, max_passes)]


def _same_wrap(keys, i: int, j: int, k: int) -> bool:
    """Three points of one run round a curved solid: the chord skipping the middle one cuts the solid."""
    run = [keys[n] for n in (i, j, k)]
    return all(
        isinstance(key, tuple) and len(key) > 2 and key[1] in ("side", "cell") and key[:2] == run[0][:2]
        for key in run
    )


def shortcut_indices(world, path: Array, max_passes: int = 8, keys=None) -> list[int]:
    """The indices of `path` that `shortcut` keeps (so per-vertex data can follow the path).

    With the search's `keys`, chords between points of one wrap round a
    curved solid (consecutive vertices of a circumscribed polygon) are not
    tried: they always cut it.
    """
    pts = [np.asarray(p, float) for p in path]
    kept = list(range(len(pts)))
    for _ in range(max_passes):
        changed = False
        i = 0
        while i + 2 < len(kept):
            if keys is not None and _same_wrap(keys, kept[i], kept[i + 1], kept[i + 2]):
                i += 1
            elif _sees(world, pts[kept[i]], pts[kept[i + 2]]):
                del kept[i + 1]
                changed = True
            else:
                i += 1
        if not changed:
            break
    return kept


def dedupe(path: Array, tol: float = 1e-9) -> Array:
    """Remove consecutive repeated points."""
    pts = [np.asarray(path[0], float)]
    for p in path[1:]:
        if np.linalg.norm(np.asarray(p, float) - pts[-1]) > tol:
            pts.append(np.asarray(p, float))
    return np.array(pts)

"""The interface every obstacle shape offers (`Base`).

- ``signed_distance(points)``: exact, vectorised, negative inside; the planner's
  own geometry and the tests' independent check (fcl is not involved);
- ``contains(p, margin)``: inside the obstacle grown by ``margin``;
- ``distance(p)``: the signed distance of one point;
- ``aabb()``: axis-aligned bounds;
- ``segment_entry(a, b, margin)``: where a segment first comes within
  ``margin`` (the shapes that have one);
- ``to_dict()``: the scene-format object it was read from.

The fcl solid of each shape is built by `planner.collision.fcl_shapes`.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

Array = np.ndarray


class Base:
    dim: ClassVar[int]
    kind: ClassVar[str]

    def signed_distance(self, points: Array) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def contains(self, point, margin: float = 0.0) -> bool:
        """True when `point` is strictly inside the obstacle grown by `margin`."""
        p = np.asarray(point, float).reshape(1, -1)
        return bool(self.signed_distance(p)[0] < margin)

    def distance(self, point) -> float:
        return float(self.signed_distance(np.asarray(point, float).reshape(1, -1))[0])

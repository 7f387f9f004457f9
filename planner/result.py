"""What every planner returns: a frozen `PlanResult`.

Expected failures are statuses, not exceptions (as OMPL's PlannerStatus):
``ok``, ``unreachable`` (no path exists or the method cannot find one; the
reason says which proof, or that there is none), ``timeout`` (a budget of
expansions or seconds ran out first: nothing is known),
``local_minimum`` (potential-field methods), ``infeasible_turn`` (a corner no
turn of the vehicle's radius can fly), ``invalid`` (a method produced a path
that fails the collision world's check: reported, never silently kept).
Bad input is an exception (`planner.scene.SceneError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from planner.geometry import path_length


class Status(str, Enum):
    OK = "ok"
    UNREACHABLE = "unreachable"
    TIMEOUT = "timeout"
    LOCAL_MINIMUM = "local_minimum"
    INFEASIBLE_TURN = "infeasible_turn"
    INVALID = "invalid"


@dataclass(frozen=True)
class PlanStats:
    collision_checks: int = 0
    expansions: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanResult:
    status: Status
    path: tuple[tuple[float, ...], ...]  # waypoints start -> goal (the flyable path when r1/r2 > 0)
    length: float
    time_s: float  # planning time alone
    planner: str
    reason: str = ""
    stats: PlanStats = field(default_factory=PlanStats)
    subgoals: tuple[tuple[float, ...], ...] = ()  # the sub-goals the path was built from, for plots
    corners: tuple[tuple[float, ...], ...] = ()  # polyline before corner fixes (r1/r2 > 0)
    extra: dict[str, Any] = field(default_factory=dict)  # method-specific output (arcs, turn starts, ...)

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @classmethod
    def from_path(cls, path, planner: str, time_s: float, status: Status = Status.OK, **kwargs) -> PlanResult:
        pts = tuple(tuple(float(x) for x in p) for p in np.asarray(path, float))
        return cls(
            status=status,
            path=pts,
            length=path_length(np.asarray(path, float)) if pts else 0.0,
            time_s=time_s,
            planner=planner,
            **kwargs,
        )

    @classmethod
    def failure(cls, status: Status, reason: str, planner: str, time_s: float, **kwargs) -> PlanResult:
        return cls(
            status=status,
            path=(),
            length=float("inf"),
            time_s=time_s,
            planner=planner,
            reason=reason,
            **kwargs,
        )

    def to_json(self) -> dict:
        """The CLI's JSON object (shared/scene-format.md, 'Planner result')."""
        out: dict[str, Any] = {
            "status": self.status.value,
            "path": [list(p) for p in self.path],
            "length": self.length if np.isfinite(self.length) else None,
            "time_ms": self.time_s * 1e3,
            "planner": self.planner,
        }
        if self.reason:
            out["reason"] = self.reason
        if self.corners:
            out["corners"] = [list(p) for p in self.corners]
        out.update(self.extra)
        return out

"""Road geometry on highway-env lanes.

A :class:`Road` holds a highway-env ``RoadNetwork`` of ``StraightLane`` objects (real lanes with
widths, line types and directions; the renderer draws exactly these) and answers geometric
questions for a position given numerically (floats or numpy arrays) or symbolically (CasADi):
the lateral offset from a lane's centre, which lane a point is in, and the distance to the road
edges. All lanes of a road run parallel to the x axis, forwards (+x) or backwards (-x).

Layouts:

- ``two_way``: one lane each way; lane 0 drives +x at ``y = 0``, lane 1 drives -x at
  ``y = lane_width``.
- ``same_direction``: ``n_lanes`` lanes driving +x at ``y = 0, lane_width, ...``.

Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import RoadNetwork

__all__ = ["Road", "RoadSpec", "LAYOUTS"]

LAYOUTS = ("two_way", "same_direction")


@dataclass(frozen=True)
class RoadSpec:
    """What a scenario says about its road: ``layout`` (see module doc), ``length`` [m],
    ``lane_width`` [m] and ``n_lanes`` (``two_way`` always has 2)."""

    layout: str = "two_way"
    length: float = 200.0
    lane_width: float = 4.0
    n_lanes: int = 2

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ValueError(f"road field 'layout' must be one of {LAYOUTS}, got {self.layout!r}")
        for field in ("length", "lane_width"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"road field {field!r} must be a positive number, got {value!r}")
        if not isinstance(self.n_lanes, int) or self.n_lanes < 1:
            raise ValueError(f"road field 'n_lanes' must be a positive integer, got {self.n_lanes!r}")
        if self.layout == "two_way" and self.n_lanes != 2:
            raise ValueError(f"road field 'n_lanes' must be 2 for a two_way road, got {self.n_lanes!r}")


class Road:
    """Straight lanes along x, built on highway-env's ``RoadNetwork``.

    ``lanes[i]`` is lane ``i`` (a ``StraightLane``); ``directions[i]`` is +1 (drives +x) or -1.
    """

    def __init__(self, spec: RoadSpec):
        self.spec = spec
        self.network = RoadNetwork()
        self.lanes: list[StraightLane] = []
        self.lane_indices: list[tuple[str, str, int]] = []
        length, width = float(spec.length), float(spec.lane_width)
        c, s, n = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE
        if spec.layout == "two_way":
            self._add("a", "b", StraightLane([0.0, 0.0], [length, 0.0], width=width, line_types=(c, s)))
            self._add("b", "a", StraightLane([length, width], [0.0, width], width=width, line_types=(c, n)))
        else:
            for i in range(spec.n_lanes):
                types = (c if i == 0 else s, c if i == spec.n_lanes - 1 else n)
                self._add("a", "b", StraightLane([0.0, i * width], [length, i * width], width=width, line_types=types))
        self.directions = np.array([1.0 if lane.direction[0] > 0 else -1.0 for lane in self.lanes])
        self.centres_y = np.array([float(lane.start[1]) for lane in self.lanes])
        self.widths = np.array([float(lane.width) for lane in self.lanes])
        self._centres = self.centres_y.tolist()
        self.y_min = float(np.min(self.centres_y - self.widths / 2))
        self.y_max = float(np.max(self.centres_y + self.widths / 2))

    def _add(self, start: str, end: str, lane: StraightLane) -> None:
        self.lane_indices.append((start, end, len(self.network.graph.get(start, {}).get(end, []))))
        self.network.add_lane(start, end, lane)
        self.lanes.append(lane)

    @property
    def n_lanes(self) -> int:
        return len(self.lanes)

    @property
    def length(self) -> float:
        return float(self.spec.length)

    def check_lane(self, lane: int) -> int:
        if not (isinstance(lane, (int, np.integer)) and 0 <= lane < self.n_lanes):
            raise ValueError(f"lane must be an integer in [0, {self.n_lanes - 1}], got {lane!r}")
        return int(lane)

    def lateral_offset(self, px: Any, py: Any, lane: int) -> Any:
        """Signed offset [m] of ``(px, py)`` from the centre of ``lane``, positive to the lane's
        left in its direction of travel (highway-env's lateral coordinate). Numeric or symbolic."""
        lat = self.lanes[lane].direction_lateral
        start = self.lanes[lane].start
        return (px - float(start[0])) * float(lat[0]) + (py - float(start[1])) * float(lat[1])

    def lane_at(self, px: float, py: float) -> int:
        """Index of the lane whose centre is nearest to ``(px, py)`` (numeric)."""
        best, best_d = 0, math.inf
        for i, c in enumerate(self._centres):
            d = abs(py - c)
            if d < best_d:
                best, best_d = i, d
        return best

    def on_road(self, py: Any) -> Any:
        """Whether lateral position ``py`` [m] lies between the road edges (numeric)."""
        return (py >= self.y_min) & (py <= self.y_max)

    def edge_distances(self, py: Any) -> tuple[Any, Any]:
        """Distances [m] from ``py`` to the lower (``y_min``) and upper (``y_max``) road edges;
        both positive on the road. Numeric or symbolic."""
        return py - self.y_min, self.y_max - py

    def lane_centre(self, lane: int) -> float:
        return float(self.centres_y[lane])

"""Road geometry on highway-env lanes.

A :class:`Road` answers geometric questions for a position given numerically (floats or numpy
arrays) or symbolically (CasADi): the lateral offset from a lane's centre, which lane a point is
in, and the distance to the road edges. All lanes of a road run parallel to the x axis, forwards
(+x) or backwards (-x). ``Road.network`` / ``Road.lanes`` are the same lanes as a highway-env
``RoadNetwork`` of ``StraightLane`` objects (widths, line types, directions), which the renderer
draws; they are built on first use, so that importing or stepping the environment does not load
highway-env (and with it matplotlib and pygame). A test holds the two geometries equal.

Layouts:

- ``two_way``: one lane each way; lane 0 drives +x at ``y = 0``, lane 1 drives -x at
  ``y = lane_width``.
- ``same_direction``: ``n_lanes`` lanes driving +x at ``y = 0, lane_width, ...``.

The **drivable area** is the road plus a verge of ``verge`` metres beyond each edge (a shoulder,
then a kerb, guard rail or ditch): a vehicle whose centre leaves ``[limit_low, limit_high]``
crashes (the environment ends the episode as for a collision) and every planner problem bounds
the centre's lateral position to it (:meth:`Road.lateral_limits`). A road may have a pedestrian
**pavement** of ``pavement`` metres beyond each hard limit (a city street: ``verge = 0``, the kerb
at the road edge, people on the pavement behind it); it is beyond the drivable area, so entering it
is that crash, and the figures and videos draw it.

Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

__all__ = ["Road", "RoadSpec", "LAYOUTS"]

LAYOUTS = ("two_way", "same_direction")


@dataclass(frozen=True)
class RoadSpec:
    """What a scenario says about its road: ``layout`` (see module doc), ``length`` [m],
    ``lane_width`` [m], ``n_lanes`` (``two_way`` always has 2), ``verge`` [m], the drivable
    ground beyond each road edge, and ``pavement`` [m], the width of the pedestrian pavement beyond
    each hard limit (0: none; see the module docstring)."""

    layout: str = "two_way"
    length: float = 200.0
    lane_width: float = 4.0
    n_lanes: int = 2
    verge: float = 2.0
    pavement: float = 0.0

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ValueError(f"road field 'layout' must be one of {LAYOUTS}, got {self.layout!r}")
        for field in ("length", "lane_width"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"road field {field!r} must be a positive number, got {value!r}")
        for field in ("verge", "pavement"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value) and value >= 0):
                raise ValueError(f"road field {field!r} must be a non-negative number, got {value!r}")
        if not isinstance(self.n_lanes, int) or self.n_lanes < 1:
            raise ValueError(f"road field 'n_lanes' must be a positive integer, got {self.n_lanes!r}")
        if self.layout == "two_way" and self.n_lanes != 2:
            raise ValueError(f"road field 'n_lanes' must be 2 for a two_way road, got {self.n_lanes!r}")


class Road:
    """Straight lanes along x (see the module docstring).

    ``directions[i]`` is +1 if lane ``i`` drives +x, -1 if it drives -x; ``centres_y[i]`` and
    ``widths[i]`` [m] its centre line and width; ``y_min``/``y_max`` [m] the road edges;
    ``limit_low``/``limit_high`` [m] the edges of the drivable area; ``pavement`` [m] the width of
    the pedestrian pavement beyond each of them (0: none).
    """

    def __init__(self, spec: RoadSpec):
        self.spec = spec
        width = float(spec.lane_width)
        if spec.layout == "two_way":
            centres, directions = [0.0, width], [1.0, -1.0]
        else:
            centres, directions = [i * width for i in range(spec.n_lanes)], [1.0] * spec.n_lanes
        self.directions = np.array(directions)
        self.centres_y = np.array(centres)
        self.widths = np.full(len(centres), width)
        self._centres, self._directions = self.centres_y.tolist(), self.directions.tolist()
        self.y_min = float(np.min(self.centres_y - self.widths / 2))
        self.y_max = float(np.max(self.centres_y + self.widths / 2))
        self.limit_low = self.y_min - float(spec.verge)
        self.limit_high = self.y_max + float(spec.verge)
        self.pavement = float(spec.pavement)
        self._network: Any = None
        self._lanes: list[Any] = []

    @property
    def network(self) -> Any:
        """The lanes as a highway-env ``RoadNetwork`` (built on first use)."""
        if self._network is None:
            self._build_highway_lanes()
        return self._network

    @property
    def lanes(self) -> list[Any]:
        """``lanes[i]``: lane ``i`` as a highway-env ``StraightLane`` (built on first use)."""
        if self._network is None:
            self._build_highway_lanes()
        return self._lanes

    def _build_highway_lanes(self) -> None:
        from highway_env.road.lane import LineType, StraightLane
        from highway_env.road.road import RoadNetwork

        network, lanes = RoadNetwork(), []
        length, n = self.length, self.n_lanes
        c, s, none = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE
        for i, (y, d, w) in enumerate(zip(self._centres, self.directions, self.widths)):
            if self.spec.layout == "two_way":
                types = (c, s) if d > 0 else (c, none)
            else:
                types = (c if i == 0 else s, c if i == n - 1 else none)
            start, end = ([0.0, y], [length, y]) if d > 0 else ([length, y], [0.0, y])
            lane = StraightLane(start, end, width=float(w), line_types=types)
            network.add_lane("a" if d > 0 else "b", "b" if d > 0 else "a", lane)
            lanes.append(lane)
        self._network, self._lanes = network, lanes

    @property
    def n_lanes(self) -> int:
        return len(self._centres)

    @property
    def length(self) -> float:
        return float(self.spec.length)

    def lateral_offset(self, px: Any, py: Any, lane: int) -> Any:
        """Signed offset [m] of ``(px, py)`` from the centre of ``lane``, positive to the lane's
        left in its direction of travel (highway-env's lateral coordinate). Numeric or symbolic."""
        return (py - self._centres[lane]) * self.left_y(lane)

    def left_y(self, lane: int) -> float:
        """The y component (+1 or -1) of the unit vector pointing to ``lane``'s left in its
        direction of travel: +1 for a lane driving +x."""
        return self._directions[lane]

    def lane_at(self, px: Any, py: Any) -> Any:
        """Index of the lane whose centre is nearest to ``(px, py)`` (numeric; ties to the lower
        index); on arrays, an integer array of their shape."""
        if type(py) is not float and isinstance(py, np.ndarray):  # the same scan, elementwise
            best, best_d = np.zeros(py.shape, dtype=np.int64), np.full(py.shape, math.inf)
            for i, c in enumerate(self._centres):
                d = np.abs(py - c)
                nearer = d < best_d
                best[nearer], best_d = i, np.minimum(d, best_d)
            return best
        best, best_d = 0, math.inf
        for i, c in enumerate(self._centres):
            d = abs(py - c)
            if d < best_d:
                best, best_d = i, d
        return best

    def on_road(self, py: Any) -> Any:
        """Whether lateral position ``py`` [m] lies between the road edges (numeric)."""
        return (py >= self.y_min) & (py <= self.y_max)

    def within_limits(self, py: Any) -> Any:
        """Whether lateral position ``py`` [m] lies in the drivable area (road and verges)
        (numeric; elementwise on arrays). A centre beyond it is a crash."""
        return (py >= self.limit_low) & (py <= self.limit_high)

    def lateral_limits(self) -> tuple[float, float]:
        """The hard lateral limits ``(limit_low, limit_high)`` [m] of a vehicle's centre."""
        return self.limit_low, self.limit_high

    def edge_distances(self, py: Any) -> tuple[Any, Any]:
        """Distances [m] from ``py`` to the lower (``y_min``) and upper (``y_max``) road edges;
        both positive on the road. Numeric or symbolic."""
        return py - self.y_min, self.y_max - py

    def lane_centre(self, lane: int) -> float:
        return float(self.centres_y[lane])

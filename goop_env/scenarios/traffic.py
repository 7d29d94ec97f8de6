"""Traffic: a scenario's cars generated from a seeded generator.

A scenario's ``traffic`` field (a :class:`Traffic`: ``n_cars``, ``seed``, ``start``, ``gap``
(spacing), ``speed``, ``lanes``, the cars' ``preference``) generates its last players; its file
keeps the generator, not the cars, so a file with ``n_cars = 8`` is a scenario with 8 cars;
``scenario.with_traffic(n_cars=8, seed=3)`` in code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from goop_env.preferences import Preference
from goop_env.road import Road, RoadSpec
from goop_env.scenarios.schema import PlayerSpec, _finite, _int, _ordered

__all__ = ["Traffic"]

# the cars of the two-way road cruise: their goal counts as reached anywhere on the road, so
# reach_goal does not drive them to full throttle for the whole game (it stays their last level)
_CRUISING_GOAL = {"name": "reach_goal", "tolerance": 250.0}
_NOT_BRAKE = {"name": "not_brake", "tolerance": 0.5}  # [m/s^2] of deceleration allowed
_STAY_IN_LANE = {"name": "stay_in_lane", "margin": 0.3}  # [m] inside the lane edges
# the two-way road's cars, highest first: the paper's three levels, then a comfort tie-break (all
# control effort, the lowest level: once every preference is met, move the controls as little as possible)
_HIGHWAY_CARS = (_NOT_BRAKE, _STAY_IN_LANE, _CRUISING_GOAL, "comfort")


@dataclass(frozen=True)
class Traffic:
    """Cars generated from a seeded generator (``numpy.random.default_rng(seed)``), appended to a
    scenario's other players as ``car_0 .. car_{n_cars-1}``:

    - ``n_cars``: how many; ``lanes``: the lanes they drive in (None: every lane of the road), as
      evenly as they divide (shuffled: which car gets the extra one is drawn);
    - in each lane, in order along the road, the first car's centre is at ``x = start +
      U(0, gap[1] - gap[0])`` [m] and every next one ``U(gap[0], gap[1])`` [m] further (the
      spacing, i.e. the density: mean gap ``(gap[0] + gap[1]) / 2``); lateral position the
      lane's centre;
    - speeds ``U(speed[0], speed[1])`` [m/s] along the lane's direction of travel (both
      directions on a two-way road);
    - each car's goal is the end of the road in its lane's direction, its ``preference``
      (default: the highway cars', cruising) and its top speed ``max_speed`` (None: the model's).

    Cars are named in order of ``x``. The same fields give the same cars; the scenario checks that
    they fit on the road and that no two vehicles overlap in any Monte Carlo variation (the
    generator is a start, the perturbation varies it)."""

    n_cars: int
    seed: int = 0
    start: float = 15.0
    gap: tuple[float, float] = (15.0, 35.0)
    speed: tuple[float, float] = (6.0, 10.0)
    lanes: tuple[int, ...] | None = None
    preference: Preference = field(default_factory=lambda: Preference.of(*_HIGHWAY_CARS))
    max_speed: float | None = None

    def __post_init__(self) -> None:
        _int("traffic.n_cars", self.n_cars, 1)
        _int("traffic.seed", self.seed, 0)
        object.__setattr__(self, "start", _finite("traffic.start", self.start))
        object.__setattr__(self, "gap", _ordered("traffic.gap", self.gap, positive=True))
        object.__setattr__(self, "speed", _ordered("traffic.speed", self.speed, nonneg=True))
        if self.lanes is not None:
            if isinstance(self.lanes, (str, bytes)) or not isinstance(self.lanes, (list, tuple)) or not self.lanes:
                raise ValueError(f"scenario field 'traffic.lanes' must be a non-empty list of lane indices, "
                                 f"got {self.lanes!r}")
            for lane in self.lanes:
                _int("traffic.lanes", lane, 0)
            if len(set(self.lanes)) != len(self.lanes):
                raise ValueError(f"scenario field 'traffic.lanes' lists a lane twice, got {list(self.lanes)!r}")
            object.__setattr__(self, "lanes", tuple(self.lanes))
        if not isinstance(self.preference, Preference):
            raise ValueError(f"scenario field 'traffic.preference' must be a Preference, got {self.preference!r}")
        if self.max_speed is not None:
            object.__setattr__(self, "max_speed", _finite("traffic.max_speed", self.max_speed, positive=True))
            if self.speed[1] > self.max_speed:
                raise ValueError(f"scenario field 'traffic.speed' must stay within traffic.max_speed = "
                                 f"{self.max_speed:g}, got {list(self.speed)!r}")

    def cars(self, road: RoadSpec) -> tuple[PlayerSpec, ...]:
        """The generated cars on ``road`` (module docstring of :class:`Traffic`)."""
        geometry = Road(road)
        lanes = self.lanes if self.lanes is not None else tuple(range(geometry.n_lanes))
        if max(lanes) >= geometry.n_lanes:
            raise ValueError(f"scenario field 'traffic.lanes' must be lanes < {geometry.n_lanes}, got {list(lanes)!r}")
        rng = np.random.default_rng(self.seed)
        lane_of = rng.permutation(np.resize(np.array(lanes), self.n_cars))
        low, high = self.gap
        drawn = []
        for lane in lanes:
            count = int(np.sum(lane_of == lane))
            if count == 0:
                continue
            xs = self.start + np.cumsum(np.concatenate([[rng.uniform(0.0, high - low)], rng.uniform(low, high, count - 1)]))
            speeds = rng.uniform(*self.speed, count)
            drawn += [(round(float(x), 2), int(lane), round(float(v), 2)) for x, v in zip(xs, speeds)]
        drawn.sort(key=lambda c: (c[0], c[1]))
        cars = []
        for k, (x, lane, v) in enumerate(drawn):
            direction, y = float(geometry.directions[lane]), geometry.lane_centre(lane)
            goal = (geometry.length if direction > 0 else 0.0, y)
            cars.append(PlayerSpec(f"car_{k}", "car", (x, y), (direction * v, 0.0), lane, goal, self.preference,
                                   self.max_speed))
        return tuple(cars)

    def farthest(self, road: RoadSpec) -> float:
        """The largest ``x`` [m] a car can get, whatever the seed: ``start``, the first gap's
        jitter and ``gap[1]`` for every further car of the fullest lane."""
        n_lanes = len(self.lanes) if self.lanes is not None else Road(road).n_lanes
        per_lane = -(-self.n_cars // n_lanes)
        return self.start + (self.gap[1] - self.gap[0]) + (per_lane - 1) * self.gap[1]

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_cars": self.n_cars, "seed": self.seed, "start": self.start, "gap": list(self.gap),
            "speed": list(self.speed),
            **({} if self.lanes is None else {"lanes": list(self.lanes)}),
            "preference": self.preference.to_list(),
            **({} if self.max_speed is None else {"max_speed": self.max_speed}),
        }

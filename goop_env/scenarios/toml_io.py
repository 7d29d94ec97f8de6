"""Reading scenarios: from a mapping laid out like :meth:`Scenario.to_dict` and from the TOML
file :meth:`Scenario.to_toml` writes (:func:`load_scenario` reads it back)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Mapping

from goop_env.preferences import Preference
from goop_env.road import RoadSpec
from goop_env.scenarios.scenario import Scenario
from goop_env.scenarios.schema import Perturbation, PlannerDefaults, PlayerSpec
from goop_env.scenarios.traffic import Traffic

__all__ = ["load_scenario", "scenario_from_dict"]

_TOP_KEYS = {"name", "description", "dt", "T_g", "collision_radius", "collision_width", "dynamics", "dynamics_params", "road",
             "planner", "perturbation", "players", "observation", "action", "traffic"}
_PLAYER_KEYS = {"name", "role", "position", "velocity", "lane", "goal", "preference", "max_speed"}
_REQUIRED_PLAYER_KEYS = _PLAYER_KEYS - {"max_speed"}
_TRAFFIC_KEYS = {"n_cars", "seed", "start", "gap", "speed", "lanes", "preference", "max_speed"}


def _table(where: str, value: Any, keys: set[str]) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"scenario field {where!r} must be a table, got {value!r}")
    unknown = set(value) - keys
    if unknown:
        raise ValueError(f"unknown scenario field(s) {sorted(unknown)} in {where!r}; expected {sorted(keys)}")
    return dict(value)


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build and validate a scenario from a mapping laid out like :meth:`Scenario.to_dict`."""
    data = _table("scenario", data, _TOP_KEYS)
    for required in ("name", "road", "players"):
        if required not in data:
            raise ValueError(f"scenario field {required!r} is missing")
    road = RoadSpec(**_table("road", data["road"], {"layout", "length", "lane_width", "n_lanes", "verge", "pavement"}))
    if not isinstance(data["players"], list):
        raise ValueError(f"scenario field 'players' must be a list of tables, got {data['players']!r}")
    players = []
    for i, raw in enumerate(data["players"]):
        p = _table(f"players[{i}]", raw, _PLAYER_KEYS)
        missing = _REQUIRED_PLAYER_KEYS - set(p)
        if missing:
            raise ValueError(f"scenario field(s) {sorted(missing)} missing in 'players[{i}]'")
        if not isinstance(p["preference"], list):
            raise ValueError(f"scenario field 'players[{i}].preference' must be a list, got {p['preference']!r}")
        p["preference"] = Preference.of(*p["preference"])
        players.append(PlayerSpec(**p))
    kwargs: dict[str, Any] = {k: data[k] for k in ("dt", "T_g", "collision_radius", "collision_width", "dynamics",
                                                   "observation", "action")
                              if k in data}
    if "dynamics_params" in data:
        kwargs["dynamics_params"] = _table("dynamics_params", data["dynamics_params"], set(data["dynamics_params"]))
    if "planner" in data:
        kwargs["planner"] = PlannerDefaults(**_table("planner", data["planner"], {"T", "T_l", "order", "first_prediction",
                                                                                  "contingency", "hypotheses", "T_mixed"}))
    if "perturbation" in data:
        pert = _table("perturbation", data["perturbation"], {"position", "speed"})
        if "position" in pert:
            pert["position"] = tuple(pert["position"]) if isinstance(pert["position"], list) else pert["position"]
        kwargs["perturbation"] = Perturbation(**pert)
    if "traffic" in data:
        traffic = _table("traffic", data["traffic"], _TRAFFIC_KEYS)
        if "n_cars" not in traffic:
            raise ValueError("scenario field 'traffic.n_cars' is missing")
        if "preference" in traffic:
            if not isinstance(traffic["preference"], list):
                raise ValueError(f"scenario field 'traffic.preference' must be a list, got {traffic['preference']!r}")
            traffic["preference"] = Preference.of(*traffic["preference"])
        kwargs["traffic"] = Traffic(**traffic)
        players += kwargs["traffic"].cars(road)
    return Scenario(
        name=data["name"], description=data.get("description", ""), road=road, players=tuple(players), **kwargs
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file; a malformed or invalid file raises ``ValueError``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise ValueError(f"cannot read scenario file {str(path)!r}: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"scenario file {str(path)!r} is not valid TOML: {err}") from err
    try:
        return scenario_from_dict(data)
    except TypeError as err:  # a wrong field inside a nested dataclass
        raise ValueError(f"scenario file {str(path)!r}: {err}") from err

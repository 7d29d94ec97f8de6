"""Result 1 of the paper, stated as geometry on a rollout record: on the same road and initial
states, the ``highway`` and ``city`` preference orders lead to different behaviour.

:func:`criteria` checks the paper's description ("Qualitative evaluation") on one record, with
the lane edges, road edges, centre line and hard limits of :mod:`goop_env.road`:

- ``highway``: ``car_0`` leaves its lane (its centre beyond its lane's edge) at some step;
  ``car_1``'s centre leaves the road at some step; the ambulance ends ahead of ``car_0``; no
  collision and nobody beyond the hard limit;
- ``city``: no vehicle's centre leaves the road; ``car_0`` stays in its lane and moves towards
  its edge (at least half-way from its centre line); the ambulance's centre crosses the centre
  line into the opposite lane; ``car_1`` moves towards the road centre at some step (by at least
  ``TOWARDS_CENTRE`` metres); the ambulance passes ``car_0``; no collision.

:func:`study` plays seed 0 unperturbed and Monte Carlo variations of both scenarios and reports
the rate at which each criterion holds.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

__all__ = ["criteria", "study", "SCENARIOS", "TOWARDS_CENTRE"]

SCENARIOS = ("highway", "city")
TOWARDS_CENTRE = 0.5  # [m] car_1's least move towards the road centre that counts


def criteria(record: Any) -> dict[str, bool]:
    """The Result 1 criteria of the record's scenario (``highway`` or ``city``), by name."""
    from goop_env.scenarios import scenario_from_dict

    scenario = scenario_from_dict(record.scenario)
    road = scenario.make_road()
    S = record.states_array  # (steps + 1, N, n)
    idx = {a: i for i, a in enumerate(record.agents)}
    y = {a: S[:, i, 1] for a, i in idx.items()}
    x_end = {a: float(S[-1, i, 0]) for a, i in idx.items()}
    lane = {p.name: p.lane for p in scenario.players}
    offset = {a: np.abs(y[a] - road.lane_centre(lane[a])) for a in idx}
    half = {a: float(road.widths[lane[a]]) / 2 for a in idx}
    on_road = {a: bool(np.all(road.on_road(y[a]))) for a in idx}
    no_collision = not any(record.collision.values())
    within_limits = not any((record.off_limits or {}).values()) and all(
        bool(np.all(road.within_limits(y[a]))) for a in idx)
    passed = x_end["ambulance"] > x_end["car_0"]
    name = record.scenario.get("name", scenario.name)
    if name.startswith("highway"):
        return {
            "car_0 leaves its lane": bool(np.any(offset["car_0"] > half["car_0"])),
            "car_1 leaves the road": not on_road["car_1"],
            "ambulance ends ahead of car_0": passed,
            "no collision": no_collision,
            "nobody beyond the hard limit": within_limits,
        }
    if name.startswith("city"):
        centre = 0.5 * (road.y_min + road.y_max)
        opposite = road.lane_centre(lane["car_1"])  # the ambulance's opposite lane is car_1's
        crossed = np.any(np.sign(y["ambulance"] - centre) == np.sign(opposite - centre))
        towards = np.abs(y["car_1"] - centre)
        return {
            "nobody leaves the road": all(on_road.values()),
            "car_0 stays in its lane": bool(np.all(offset["car_0"] <= half["car_0"])),
            "car_0 moves towards its edge": bool(np.max(offset["car_0"]) >= 0.5 * half["car_0"]),
            "ambulance crosses the centre line": bool(crossed),
            "car_1 moves towards the centre": bool(towards[0] - np.min(towards) >= TOWARDS_CENTRE),
            "ambulance passes car_0": passed,
            "no collision": no_collision,
        }
    raise ValueError(f"Result 1 has criteria for {SCENARIOS}, not for scenario {name!r}")


def study(seeds: Sequence[int], *, scenarios: Sequence[str] = SCENARIOS, policy: str = "all=lexibr",
          progress: bool = False, **options: Any) -> dict[str, dict[str, Any]]:
    """Per entry of ``scenarios`` (a built-in name or a scenario TOML file whose scenario is
    named ``highway...`` or ``city...``): ``nominal`` (the criteria on seed 0 unperturbed),
    ``variations`` (the criteria on each of ``seeds`` with ``perturb=True``) and ``rates`` (per
    criterion, the fraction of variations where it holds; NaN without seeds). ``options`` go to the planner
    (``L``, ``T``, ...)."""
    from agents.base import make_policies, parse_assignments
    from goop.scenarios import resolve_scenario
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    resolved = {name: resolve_scenario(name) for name in scenarios}  # a bad entry fails before any episode
    out: dict[str, dict[str, Any]] = {}
    for name, scenario in resolved.items():
        env = GoopEnv(scenario)
        policies = make_policies(env, parse_assignments(policy, env.possible_agents), **options)
        nominal = criteria(rollout(env, policies, seed=0, perturb=False))
        variations = [criteria(rollout(env, policies, seed=s, perturb=True)) for s in seeds]
        rates = {k: float(np.mean([v[k] for v in variations])) if variations else float("nan") for k in nominal}
        out[name] = {"nominal": nominal, "variations": variations, "rates": rates}
        if progress:
            print(name, "nominal", nominal, "rates", rates, flush=True)
    return out

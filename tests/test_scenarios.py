"""Scenarios: validation names the field, TOML round trip, Monte Carlo sampling."""

import dataclasses
import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from goop_env.preferences import colliding
from goop_env.scenarios import LEVELS, SCENARIOS, get_scenario, load_scenario, scenario_from_dict
from goop_env.scenarios.catalogue import BUILTIN_DIR, BUILTIN_NAMES

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_toml_round_trip(name, tmp_path):
    scenario = get_scenario(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(scenario.to_toml())
    assert load_scenario(path) == scenario


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_states_the_game(name):
    s = get_scenario(name)
    assert s.dt > 0 and s.T_g >= 1 and s.collision_radius > 0
    assert 1 <= s.planner.T_l <= s.planner.T
    assert s.agents[0] == "ambulance" and all(p.goal for p in s.players)


SPARE = 3.0  # [s] the ambulance alone at its limits crosses its goal line this long before the game ends


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_the_ambulance_alone_reaches_its_goal_with_time_to_spare(name):
    """From the worst start of the Monte Carlo variations (the farthest back and the slowest), the
    ambulance alone at full throttle crosses its goal line (within reach_goal's tolerance) in the
    game length less SPARE seconds."""
    s = get_scenario(name)
    model, road = s.make_model(), s.make_road()
    i = s.agents.index("ambulance")
    p = s.players[i]
    direction = float(road.directions[p.lane])
    low, high = s.initial_state_box(model)
    back = low[i][0] if direction > 0 else high[i][0]  # the start farthest from the goal line
    slowest = max(float(model.speed(s.initial_states(model)[i])) - s.perturbation.speed, 0.0)
    to_drive = direction * (p.goal[0] - back) - p.preference.goal_tolerance
    steps = s.T_g - round(SPARE / s.dt)
    assert to_drive > 0 and steps > 0
    assert model.full_throttle_travel(slowest, steps, p.max_speed) >= to_drive


def test_levels_are_built_in_registered_and_ordered():
    import goop_env

    assert list(LEVELS["highway"]) == ["highway-wide", "highway", "highway-traffic", "highway-dense"]
    registered = set(goop_env.REGISTERED_IDS.values())
    for names in LEVELS.values():
        assert len(names) >= 3 and len(set(names)) == len(names)
        assert all(n in SCENARIOS and n in registered for n in names)
    wide, paper, traffic, dense = (get_scenario(n) for n in LEVELS["highway"])
    assert wide.road.lane_width == 3.0 and wide.road.verge == 0.5 and wide.agents == paper.agents

    def start(s):  # the same start along the road, in the same lanes (their centres move with the width)
        return [(q.position[0], q.velocity, q.goal[0], q.lane, q.preference, q.max_speed) for q in s.players]

    assert start(wide) == start(paper) and (wide.planner, wide.perturbation) == (paper.planner, paper.perturbation)
    assert dense.traffic.n_cars == 10 and dense.traffic.farthest(dense.road) <= dense.road.length
    assert len(dense.players) > len(traffic.players) > len(paper.players)
    for s in (wide, traffic, dense):  # the same ambulance, game length and perturbation
        assert (s.player("ambulance"), s.T_g, s.perturbation) == \
            (paper.player("ambulance"), paper.T_g, paper.perturbation)
    assert "3.0 m lanes" in wide.description and "10 cars" in dense.description  # they say what they are


def test_sampling_is_seeded_and_bounded():
    s = get_scenario("overtake")
    a, b = s.sample(np.random.default_rng(5)), s.sample(np.random.default_rng(5))
    assert a == b and a != s
    dpx, dpy = s.perturbation.position
    for p0, p1 in zip(s.players, a.players):
        assert abs(p1.position[0] - p0.position[0]) <= dpx and abs(p1.position[1] - p0.position[1]) <= dpy
        assert abs(p1.velocity[0] - p0.velocity[0]) <= s.perturbation.speed


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("dt",), -0.1, "dt"),
        (("T_g",), 0, "T_g"),
        (("collision_radius",), "wide", "collision_radius"),
        (("dynamics",), "hovercraft", "dynamics"),
        (("road", "layout"), "roundabout", "layout"),
        (("planner", "T_l"), 99, "T_l"),
        (("players", 0, "role"), "truck", "role"),
        (("players", 1, "lane"), 7, "lane"),
        (("players", 0, "position"), [0.0, float("nan")], "position"),
    ],
)
def test_bad_values_name_the_field(path, value, field):
    data = get_scenario("highway").to_dict()
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ValueError, match=field):
        scenario_from_dict(data)


def test_unknown_objective_in_file_is_refused(tmp_path):
    text = get_scenario("city").to_toml().replace('"not_brake"', '"not_honk"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match="not_honk"):
        load_scenario(path)


def test_broken_and_missing_files(tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [unclosed")
    with pytest.raises(ValueError, match="broken.toml"):
        load_scenario(broken)
    with pytest.raises(ValueError, match="nowhere.toml"):
        load_scenario(tmp_path / "nowhere.toml")


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(ValueError, match="highway"):
        get_scenario("motorway")
    with pytest.raises(ValueError, match="'motorway'"):
        get_scenario("motorway")


def test_scenarios_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        get_scenario("highway").dt = 0.2


# -- the built-in files ---------------------------------------------------------------------------

# per built-in, in the order SCENARIOS lists them: the first 16 hex digits of the sha256 of its layout
# (_layout), as the Python definitions built it before the built-ins became TOML files; a change to a
# file that changes its scenario fails here (change the digest with the scenario, on purpose;
# overtake's since its planner.T_mixed and planner.hypotheses)
BUILT_IN = {
    "highway": "e81960866eb9c94f",
    "city": "aac761f8c5ef3164",
    "overtake": "2b790eb4f25530df",
    "overtake-k2": "ef86da8aabee146b",
    "highway-traffic": "51d448fe44466ba9",
    "highway-wide": "706ec929b7d91c13",
    "highway-dense": "e5c01fbad0780efd",
}


def _layout(scenario):
    """Every field of ``scenario``: its file's layout, and the same with its generated cars listed."""
    return json.dumps([scenario.to_dict(), dataclasses.replace(scenario, traffic=None).to_dict()], sort_keys=True)


def test_built_in_files_are_the_scenarios_the_python_definitions_built():
    assert list(SCENARIOS) == list(BUILT_IN) == list(BUILTIN_NAMES)
    for name, digest in BUILT_IN.items():
        assert hashlib.sha256(_layout(SCENARIOS[name]).encode()).hexdigest()[:16] == digest, name


def test_built_in_files_are_one_per_scenario_and_package_data():
    """One ``<name>.toml`` per built-in, each the scenario of that name, and pyproject.toml's
    package data ships them all (the wheel holds them)."""
    files = sorted(BUILTIN_DIR.iterdir())
    assert [f.name for f in files] == sorted(f"{name}.toml" for name in BUILTIN_NAMES)
    assert all(SCENARIOS[name].name == name for name in BUILTIN_NAMES)
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert all(any(f.relative_to(BUILTIN_DIR.parent).match(p) for p in patterns["goop_env.scenarios"]) for f in files)


# -- traffic -------------------------------------------------------------------------------------

TRAFFIC = get_scenario("highway-traffic")


def _overlapping(scenario):
    return any(colliding([p.position for p in scenario.players], scenario.collision_radius, scenario.collision_width))


@pytest.mark.parametrize("n_cars", [1, 4, 8])
def test_traffic_builds_from_a_seed_reproducibly_and_seeds_differ(n_cars):
    a, b = TRAFFIC.with_traffic(n_cars=n_cars, seed=7), TRAFFIC.with_traffic(n_cars=n_cars, seed=7)
    assert a == b and a.players == b.players
    assert len(a.players) == n_cars + 1 and a.agents == ["ambulance"] + [f"car_{k}" for k in range(n_cars)]
    assert [p.position for p in a.players] != [p.position for p in TRAFFIC.with_traffic(n_cars=n_cars, seed=8).players]
    assert scenario_from_dict(a.to_dict()) == a


def test_traffic_cars_are_in_range_both_directions_and_start_apart():
    traffic = TRAFFIC.traffic
    assert 4 <= traffic.n_cars <= 8
    road = TRAFFIC.make_road()
    for seed in range(20):
        s = TRAFFIC.with_traffic(seed=seed, n_cars=8)
        cars = s.players[1:]
        assert {p.lane for p in cars} == {0, 1}  # both directions
        for p in cars:
            direction = road.directions[p.lane]
            assert traffic.start <= p.position[0] <= s.road.length and p.position[1] == road.lane_centre(p.lane)
            assert traffic.speed[0] <= direction * p.velocity[0] <= traffic.speed[1] and p.velocity[1] == 0.0
        assert not _overlapping(s)  # a collision-free start ...
        for k in range(5):  # ... in every Monte Carlo variation
            assert not _overlapping(s.sample(np.random.default_rng(k)))


def test_a_variation_lists_its_cars_and_round_trips():
    v = TRAFFIC.sample(np.random.default_rng(3))
    assert v.traffic is None and v.agents == TRAFFIC.agents and v != TRAFFIC
    assert scenario_from_dict(v.to_dict()) == v


def test_traffic_file_is_data(tmp_path):
    text = TRAFFIC.to_toml().replace("n_cars = 6", "n_cars = 3")
    path = tmp_path / "t.toml"
    path.write_text(text)
    assert load_scenario(path) == TRAFFIC.with_traffic(n_cars=3)


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"n_cars": 0}, "traffic.n_cars"),
        ({"n_cars": 30}, "traffic.n_cars"),
        ({"seed": -1}, "traffic.seed"),
        ({"gap": [20.0, 10.0]}, "traffic.gap"),
        ({"gap": [4.0, 30.0]}, "traffic.gap"),
        ({"speed": [8.0, float("inf")]}, "traffic.speed"),
        ({"lanes": [0, 2]}, "traffic.lanes"),
        ({"lanes": [1, 1]}, "traffic.lanes"),
        ({"max_speed": 8.0}, "traffic.speed"),
        ({"start": 3.0}, "traffic.start"),
        ({"preference": [{"name": "not_honk"}]}, "not_honk"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_traffic_values_name_the_field(changes, field):
    data = TRAFFIC.to_dict()
    data["traffic"].update(changes)
    with pytest.raises(ValueError, match=field):
        scenario_from_dict(data)


def test_edited_cars_must_drop_the_generator():
    moved = dataclasses.replace(TRAFFIC.players[1], position=(40.0, 0.0))
    with pytest.raises(ValueError, match="traffic"):
        dataclasses.replace(TRAFFIC, players=TRAFFIC.players[:1] + (moved,) + TRAFFIC.players[2:])
    edited = dataclasses.replace(TRAFFIC, players=TRAFFIC.players[:1] + (moved,) + TRAFFIC.players[2:], traffic=None)
    assert scenario_from_dict(edited.to_dict()) == edited

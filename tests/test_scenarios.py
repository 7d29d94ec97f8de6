"""Scenarios: validation names the field, TOML round trip, Monte Carlo sampling."""

import dataclasses

import numpy as np
import pytest

from goop_env.scenarios import SCENARIOS, get_scenario, load_scenario, scenario_from_dict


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


def test_scenarios_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        get_scenario("highway").dt = 0.2

"""goop with other libraries: the Gymnasium IDs of the learner views (``import goop``), and every
recipe of the "Use with" section of docs/integrations.md run as written (those needing RLlib, TorchRL or
BenchMARL only where installed)."""

import importlib.util
import re
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import goop  # noqa: F401  (registers the IDs)
import goop_env
from agents.base import others_from
from agents.scripted import make_scripted
from goop.registration import GYMNASIUM_IDS
from goop_env.scenarios import get_scenario
from goop_env.vector import GoopLearnerVecEnv
from goop_env.wrappers import SingleAgentEnv

ROOT = Path(__file__).resolve().parents[1]
OTHERS = "car_0=scripted:yield,car_1=scripted:lane"


def test_one_id_per_registered_scenario_and_agent():
    expected = {(scenario, agent) for scenario in goop_env.REGISTERED_IDS.values()
                for agent in get_scenario(scenario).agents}
    assert set(GYMNASIUM_IDS.values()) == expected
    assert GYMNASIUM_IDS["goop/HighwayAmbulance-v1"] == ("highway", "ambulance")
    assert GYMNASIUM_IDS["goop/OvertakeK2Car1-v1"] == ("overtake-k2", "car_1")
    assert all(env_id in gymnasium.registry for env_id in GYMNASIUM_IDS)


def test_make_by_name_is_the_single_agent_view_and_make_vec_the_batched_one():
    env = gymnasium.make("goop/HighwayAmbulance-v1", others=OTHERS, perturb=True, max_cycles=30)
    assert isinstance(env.unwrapped, SingleAgentEnv) and env.unwrapped.others["car_0"].behaviour == "yield"
    vec = gymnasium.make_vec("goop/HighwayAmbulance-v1", num_envs=3, others=OTHERS, perturb=True, max_cycles=30)
    sync = gymnasium.make_vec("goop/HighwayAmbulance-v1", num_envs=3, vectorization_mode="sync", others=OTHERS,
                              perturb=True, max_cycles=30)
    assert isinstance(vec, GoopLearnerVecEnv) and vec.spec.id == "goop/HighwayAmbulance-v1"
    np.testing.assert_allclose(vec.reset(seed=5)[0], sync.reset(seed=5)[0], atol=1e-6)
    np.testing.assert_allclose(vec.reset(seed=5)[0][1], env.reset(seed=6)[0], atol=1e-6)  # game 1: seed 5 + 1
    rng = np.random.default_rng(0)
    for _ in range(40):  # across an autoreset (next_step in both)
        action = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        for x, y in zip(vec.step(action)[:4], sync.step(action)[:4]):
            np.testing.assert_allclose(x, y, atol=1e-5)


def test_others_as_a_mapping_of_names_and_built_policies_or_a_callable():
    def build(game):
        return {**make_scripted(game, ["car_0"], "yield"), **make_scripted(game, ["car_1"], "lane")}

    by_text = gymnasium.make("goop/HighwayAmbulance-v1", others=OTHERS).unwrapped
    by_mapping = gymnasium.make("goop/HighwayAmbulance-v1", others={"car_0": "scripted:yield",
                                                                    "car_1": "scripted:lane"}).unwrapped
    by_callable = gymnasium.make("goop/HighwayAmbulance-v1", others=build).unwrapped
    for env in (by_text, by_mapping, by_callable):
        env.reset(seed=1)
        for _ in range(25):  # easing off behind car_0, which yields: no crash
            *_, terminated, truncated, _ = env.step(np.array([-0.5, 0.0], dtype=np.float32))
            assert not (terminated or truncated)
    np.testing.assert_allclose(by_text.game.x, by_mapping.game.x)
    np.testing.assert_allclose(by_text.game.x, by_callable.game.x)
    constant = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"))
    mixed = SingleAgentEnv("highway", "ambulance", others_from(
        {"car_0": make_scripted(constant.game, ["car_0"], "constant")["car_0"], "car_1": "scripted:lane"}, "ambulance"))
    assert mixed.others["car_0"].behaviour == "constant" and mixed.others["car_1"].behaviour == "lane"


@pytest.mark.parametrize("make, kwargs, match", [
    (gymnasium.make, {"perturbb": True}, r"unknown option\(s\) \['perturbb'\] for SingleAgentEnv"),
    (gymnasium.make, {"others": "scripted:fly"}, r"unknown scripted behaviour 'fly'"),
    (gymnasium.make, {"others": {"ambulance": "scripted:lane"}}, r"names the learner 'ambulance'"),
    (gymnasium.make, {"others": "car_0=scripted:yield"}, r"no policy for agent 'car_1'"),
    (gymnasium.make, {"others": 3}, r"others must be a policy name"),
    (gymnasium.make_vec, {"others": {"car_0": object(), "car_1": "scripted:lane"}}, r"agent 'car_0' must be a policy"),
    (gymnasium.make_vec, {"autoreset_mode": "never"}, r"autoreset_mode must be one of"),
])
def test_bad_options_are_value_errors_naming_them(make, kwargs, match):
    with pytest.raises(ValueError, match=match):
        make("goop/HighwayAmbulance-v1", **kwargs)


def test_the_batched_view_refuses_built_policies():
    game = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance")).game
    with pytest.raises(ValueError, match=r"\['car_0'\] of a batched learner view must be policy names"):
        gymnasium.make_vec("goop/HighwayAmbulance-v1", num_envs=2,
                           others={"car_0": make_scripted(game, ["car_0"], "yield")["car_0"], "car_1": "scripted:lane"})


# -- the recipes of docs/integrations.md ------------------------------------------------------


def _recipes() -> list:
    text = (ROOT / "docs" / "integrations.md").read_text()
    section = text.split("\n## Use with\n", 1)[1].split("\n## ", 1)[0]
    out = []
    for k, block in enumerate(re.findall(r"```python\n(.*?)```", section, flags=re.S)):
        requires = re.match(r"# requires: (.+)\n", block)
        assert requires, f"recipe {k} of 'Use with' must start with '# requires: MODULE ...'"
        modules = requires.group(1).split()
        out.append(pytest.param(block, modules, id=f"{k}-{'+'.join(modules)}"))
    return out


RECIPES = _recipes()


def test_every_library_the_issue_names_has_a_recipe():
    needs = {m for p in RECIPES for m in p.values[1]}
    assert {"gymnasium", "stable_baselines3", "supersuit", "ray.rllib", "torchrl", "benchmarl"} <= needs


@pytest.mark.parametrize("code, modules", RECIPES)
def test_readme_recipe_runs(code, modules, tmp_path, monkeypatch):
    for module in modules:
        if importlib.util.find_spec(module.split(".")[0]) is None:
            pytest.skip(f"{module} is not installed")
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(code, "docs/integrations.md (Use with)", "exec"), {"__name__": "readme_recipe"})


def test_fixed_shape_infos_keep_the_padded_violations_only():
    from pettingzoo.test import parallel_api_test

    from goop_env.wrappers import fixed_shape_infos

    env = fixed_shape_infos(goop_env.parallel_env("highway"))
    parallel_api_test(fixed_shape_infos(goop_env.parallel_env("highway")), num_cycles=30)
    plain = goop_env.parallel_env("highway")
    _, infos = env.reset(seed=0)
    plain.reset(seed=0)
    zero = {a: np.zeros(2, dtype=np.float32) for a in env.possible_agents}
    *_, infos = env.step(zero)
    *_, reference = plain.step(zero)
    K = {p.name: p.preference.K for p in get_scenario("highway").players}
    K_max = max(K.values())
    assert K["ambulance"] < K_max  # the ambulance's violations are padded
    assert {len(info["violations_padded"]) for info in infos.values()} == {K_max}
    assert all("violations" not in info for info in infos.values())
    for agent, info in reference.items():
        np.testing.assert_array_equal(infos[agent]["violations_padded"], info["violations_padded"])
    np.testing.assert_array_equal(env.state(), plain.state())
    assert all(isinstance(v, (bool, int, float, np.ndarray, np.number, np.bool_)) for info in infos.values()
               for v in info.values())  # numbers only: a tensor library stacks them
    while env.agents:  # the outcome as its index in OUTCOMES at the last step, -1 before
        assert all(info["outcome_index"] == -1 for info in infos.values())
        *_, infos = env.step({a: np.array([-4.0, 0.0], dtype=np.float32) for a in env.agents})
        *_, reference = plain.step({a: np.array([-4.0, 0.0], dtype=np.float32) for a in plain.agents})
    from goop_env.outcomes import OUTCOMES

    assert {a: OUTCOMES[i["outcome_index"]] for a, i in infos.items()} == {a: i["outcome"] for a, i in reference.items()}


def test_the_benchmarl_tasks_are_the_registered_scenarios():
    pytest.importorskip("benchmarl")
    from goop.benchmarl import GoopTask

    assert {t.name for t in GoopTask} == {s.upper().replace("-", "_") for s in goop_env.REGISTERED_IDS.values()}
    task = GoopTask.HIGHWAY_TRAFFIC.get_task(config={"max_cycles": 12})
    env = task.get_env_fun(1, True, 0, "cpu")()
    assert task.max_steps(env) == 12 and list(task.group_map(env)) == ["agents"]
    assert env.rollout(5)["next", "agents", "info", "violations_padded"].shape[1] == len(env.group_map["agents"])

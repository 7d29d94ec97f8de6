"""The architecture's rules, held by tests: imports run one way (goop -> agents -> goop_env) and
in no circle inside a package, ``import goop_env`` stays light, and each rule has one definition
(model semantics, road geometry, collisions, atomic writing, planner options and errors)."""

import ast
import os
from collections import deque
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from goop_env.dynamics import MODELS, make_model
from goop_env.env import GoopEnv
from goop_env.files import atomic_output, atomic_write_text, check_suffix
from goop_env.preferences import colliding
from goop_env.road import Road, RoadSpec

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"goop_env": 0, "agents": 1, "goop": 2}  # a package may import only lower layers


def _import_statements(path: Path, package: str | None = None) -> list[tuple[int, str, list[str]]]:
    """Every import statement of ``path`` (module level or inside any function): its line, the
    module it names and the names it imports from it (``[]`` for ``import m``). A relative import
    is resolved in ``package`` (the package ``path`` is in), and left out without it."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and (node.level == 0 or package is not None):
            parts = [] if node.level == 0 else package.split(".")[:len(package.split(".")) - node.level + 1]
            module = ".".join(parts + ([node.module] if node.module else []))
            out.append((node.lineno, module, [alias.name for alias in node.names]))
    return out


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every module an absolute ``import`` statement of ``path`` names (module level or inside
    any function), with its line (a relative import stays inside its package)."""
    return [(line, module) for line, module, _ in _import_statements(path)]


def _import_graph(root: Path, packages: list[str]) -> dict[str, set[str]]:
    """``{module: the modules of packages it imports}`` for every module of ``packages`` (folders
    of ``root``; a package's ``__init__.py`` is the package's own name). ``from m import a``
    imports ``m.a`` when that is a module, else ``m``."""
    paths = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            paths[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for module, path in paths.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        graph[module] = set()
        for _, imported, names in _import_statements(path, package):
            submodules = {f"{imported}.{name}" for name in names} & paths.keys()
            graph[module] |= submodules if names and len(submodules) == len(names) else submodules | {imported}
        graph[module] = {name for name in graph[module] if name in paths and name != module}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph``, each once as ``[a, b, ..., a]`` from its first module in
    sorted order: the shortest cycle through each module that is on one."""
    found = set()
    for start in sorted(graph):
        path = _path(graph, sorted(graph[start]), start)
        if path is not None:
            ring = [start] + path[:-1]
            first = ring.index(min(ring))
            found.add(tuple(ring[first:] + ring[:first]))
    return [[*ring, ring[0]] for ring in sorted(found)]


def _path(graph: dict[str, set[str]], sources: list[str], target: str) -> list[str] | None:
    """A shortest chain of imports from one of ``sources`` to ``target`` (both ends included), or None."""
    came_from: dict[str, str | None] = {source: None for source in sources}
    queue = deque(sources)
    while queue:
        module = queue.popleft()
        if module == target:
            chain = [module]
            while came_from[chain[-1]] is not None:
                chain.append(came_from[chain[-1]])
            return chain[::-1]
        for name in sorted(graph[module]):
            if name not in came_from:
                came_from[name] = module
                queue.append(name)
    return None


def test_imports_run_one_way():
    upward = []
    for package, layer in LAYERS.items():
        for path in sorted((ROOT / package).rglob("*.py")):
            for line, module in _imports(path):
                top = module.split(".")[0]
                if top in LAYERS and LAYERS[top] > layer:
                    upward.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert (ROOT / "goop").is_dir() and (ROOT / "agents").is_dir()
    assert not upward, "imports that run upward:\n" + "\n".join(upward)


def test_the_layer_test_sees_an_import_hidden_in_a_function(tmp_path):
    hidden = tmp_path / "m.py"
    hidden.write_text("def f():\n    from agents.base import make_policies\n    return make_policies\n")
    assert (2, "agents.base") in _imports(hidden)


def test_no_import_cycle_inside_the_packages():
    cycles = _cycles(_import_graph(ROOT, list(LAYERS)))
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(cycle) for cycle in cycles)


def test_the_cycle_test_sees_a_cycle_through_a_relative_import_in_a_function(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "a.py").write_text("from pkg.sub import b\n")
    (package / "sub" / "b.py").write_text("def f():\n    from ..a import x\n    return x\n")
    (package / "c.py").write_text("import pkg.a\nfrom . import a\n")  # into the cycle, not on it
    graph = _import_graph(tmp_path, ["pkg"])
    assert graph["pkg.c"] == {"pkg.a"} and graph["pkg.sub.b"] == {"pkg.a"}
    assert _cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.a"]]
    (package / "sub" / "b.py").write_text("x = 1\n")
    assert _cycles(_import_graph(tmp_path, ["pkg"])) == []


def test_import_goop_env_is_light():
    code = ("import sys, goop_env, goop_env.wrappers, goop_env.rollout\n"
            "print(sorted(m for m in ('casadi', 'matplotlib', 'stable_baselines3', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.stdout.strip() == "[]"


# -- the model owns its semantics -------------------------------------------------------------


def _random_state(model, rng, min_speed):
    x = rng.uniform(-5, 5, model.state_dim)
    if model.speed_index is not None:
        x[model.speed_index] = rng.uniform(min_speed, 10.0)
    return x


@pytest.mark.parametrize("name", sorted(MODELS))
def test_inferred_control_is_the_applied_control(name, rng):
    model = make_model(name, dt=0.1)
    for _ in range(20):
        x = _random_state(model, rng, 1.0)
        u = rng.uniform(0.8 * model.control_low, 0.8 * model.control_high)
        np.testing.assert_allclose(model.infer_control(x, model.step(x, u)), u, atol=1e-9)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_braking_slows_down_without_reversing(name, rng):
    model = make_model(name, dt=0.1)
    for _ in range(20):
        x = _random_state(model, rng, 0.0)
        u = model.braking_control(x)
        assert np.all(u >= model.control_low - 1e-12) and np.all(u <= model.control_high + 1e-12)
        x1 = model.clip_state(np.asarray(model.step(x, u), float))
        assert float(model.speed(x1)) <= float(model.speed(x)) + 1e-12
        if name == "double_integrator":
            assert np.dot(x1[2:4], x[2:4]) >= -1e-12  # never reverses


def test_state_bounds_and_clipping_agree():
    bicycle = make_model("kinematic_bicycle", dt=0.1, speed_max=20.0)
    assert bicycle.state_low[bicycle.speed_index] == 0.0 and bicycle.state_high[bicycle.speed_index] == 20.0
    assert bicycle.clip_state([0.0, 0.0, 0.0, 25.0])[3] == 20.0
    assert bicycle.clip_state(np.array([0.0, 0.0, 0.0, -1.0]))[3] == 0.0
    di = make_model("double_integrator", dt=0.1)
    assert np.all(np.isinf(di.state_low)) and di.speed_index is None


# -- the road: our geometry is highway-env's lanes ------------------------------------------


@pytest.mark.parametrize("spec", [RoadSpec(), RoadSpec("same_direction", 120.0, 3.5, 3)])
def test_road_geometry_equals_the_highway_env_lanes(spec, rng):
    road = Road(spec)
    assert len(road.lanes) == road.n_lanes
    for i, lane in enumerate(road.lanes):
        assert lane.width == road.widths[i] and lane.direction_lateral[1] == road.left_y(i)
        for _ in range(10):
            p = rng.uniform([0.0, -6.0], [spec.length, 12.0])
            _, lateral = lane.local_coordinates(p)
            assert road.lateral_offset(p[0], p[1], i) == pytest.approx(lateral, abs=1e-12)


# -- one collision test -----------------------------------------------------------------------


def test_the_env_reports_collisions_with_the_one_test():
    env = GoopEnv("overtake", max_cycles=30)
    env.reset(seed=0)
    r = env.scenario.collision_radius
    while env.agents:  # the ambulance drives into car_0
        x = env.joint_state()
        gap = x[1, :2] - x[0, :2]
        _, _, _, _, infos = env.step({"ambulance": np.clip(4.0 * gap, -4, 4), "car_0": np.zeros(2), "car_1": np.zeros(2)})
        expected = colliding(env.joint_state()[:, :2], r)
        assert [infos[a]["collision"] for a in env.possible_agents] == expected
    assert infos["ambulance"]["collision"]
    assert colliding([(0.0, 0.0), (r, 0.0)], r) == [False, False]  # at exactly the radius: no collision


# -- files ------------------------------------------------------------------------------------


def test_atomic_output_leaves_nothing_on_failure_and_usual_permissions(tmp_path):
    target = tmp_path / "sub" / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_output(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert not target.exists() and list((tmp_path / "sub").iterdir()) == []
    atomic_write_text(target, "{}")
    assert target.read_text() == "{}"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    with atomic_output(target) as a, atomic_output(target) as b:  # two writers never share a temp file
        assert a != b


def test_check_suffix_names_what_and_the_accepted():
    assert check_suffix("x/clip.MP4", "video", (".mp4", ".gif")) == ".mp4"
    with pytest.raises(ValueError, match=r"video.*'\.avi'.*\.mp4"):
        check_suffix("clip.avi", "video", (".mp4", ".gif"))


# -- planner options and errors -----------------------------------------------------------------


def test_an_unknown_policy_option_is_a_value_error_naming_it():
    from agents.base import make_policies

    env = GoopEnv("highway")
    with pytest.raises(ValueError, match=r"unrelated_option.*'L'"):
        make_policies(env, {a: "lexibr" for a in env.possible_agents}, L=2, unrelated_option=3)
    with pytest.raises(ValueError, match="Ll"):
        make_policies(env, {a: "scripted:lane" for a in env.possible_agents}, Ll=2)
    # an option of another kind goes only to that kind: scripted drivers ignore the planner's L
    policies = make_policies(env, {a: "scripted:lane" for a in env.possible_agents}, L=2)
    assert set(policies) == set(env.possible_agents)


def _broken(*args, **kwargs):
    raise TypeError("a bug, not a solver failure")


@pytest.mark.parametrize("kind", ["lexibr", "baseline"])
def test_a_programming_error_in_a_stage_solve_propagates(kind):
    from agents.baseline import BaselineConfig, BaselinePlanner
    from agents.lexibr import LexIBRPlanner, PlannerConfig

    sc = GoopEnv("overtake-k2").base_scenario
    if kind == "lexibr":
        planner = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=4, T_l=2))
        planner.ibr.solve = _broken
    else:
        planner = BaselinePlanner(sc, sc.agents, BaselineConfig(T=2, T_l=1, max_rounds=1))
        planner.game.solve = _broken
    with pytest.raises(TypeError, match="a bug"):
        planner.plan(sc.initial_states(), 0)


def test_planners_infer_unobserved_actions_with_the_model():
    from agents.lexibr import LexIBRPlanner, PlannerConfig

    sc = GoopEnv("highway").base_scenario
    planner = LexIBRPlanner(sc, ["ambulance"], PlannerConfig(T=4, T_l=2, padding="repeat"))
    x0 = sc.initial_states()
    u = np.array([[0.0, 0.0], [1.0, 0.5], [-1.0, 0.0]])
    x1 = np.array([planner.model.step(x0[i], u[i]) for i in range(3)])
    planner._prev_state, planner._prev_step = x0, 0
    np.testing.assert_allclose(planner._observed_actions(x1, 1), u, atol=1e-9)


def test_the_collision_shape_is_one_ellipse_everywhere():
    from dataclasses import replace

    from goop_env.preferences import collision_residual
    from goop_env.scenarios import get_scenario

    # semi-axes 5 m along the road, 2 m across: side by side at 2.5 m is safe, 4 m behind is not
    assert colliding([(0.0, 0.0), (0.0, 2.5)], 5.0, 2.0) == [False, False]
    assert colliding([(0.0, 0.0), (4.0, 0.0)], 5.0, 2.0) == [True, True]
    assert collision_residual((0.0, 0.0), (0.0, 2.0), 5.0, 2.0) == pytest.approx(0.0)
    assert collision_residual((0.0, 0.0), (3.0, 4.0), 5.0) == pytest.approx(0.0)  # the disc
    sc = replace(get_scenario("overtake"), collision_radius=5.0, collision_width=2.0)
    assert sc.collision_shape(0.2) == (5.2, 2.2)
    env = GoopEnv(sc)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    x = env.joint_state()
    assert [infos[a]["collision"] for a in env.possible_agents] == colliding(x[:, :2], 5.0, 2.0)


def test_planners_keep_the_collision_ellipse():
    from dataclasses import replace

    from agents.base import make_policies
    from goop_env.rollout import rollout
    from goop_env.scenarios import get_scenario

    sc = replace(get_scenario("overtake-k2"), collision_radius=5.0, collision_width=2.0)
    env = GoopEnv(sc, max_cycles=30)
    record = rollout(env, make_policies(env, {a: "lexibr" for a in env.possible_agents}), seed=0)
    assert record.steps == 30 and not any(record.collision.values())

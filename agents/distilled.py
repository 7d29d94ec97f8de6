"""The distilled planner: a small network trained by imitation of the lexicographic planner
(policy kind ``distilled:PATH``, trained by ``goop distill``, see :mod:`goop.distillation`).

    goop rollout --scenario highway --policy ambulance=distilled:models/ambulance_distilled.pt,car_0=scripted:yield,car_1=scripted:lane

A model file ``X.pt`` (the network's ``state_dict``, PyTorch) comes with ``X.json`` (its training
config: the scenario it learned, ``scenario_spec``, the features, the layer sizes, the control bounds,
the teacher, the DAgger history; :func:`agents.learned.config_path`).

- **Input** (``features``): the ``kinematics`` observation of the agent
  (:class:`goop_env.observations.KinematicsObservation` with the recorded ``n_slots``), computed
  from the environment the policy was built with, whatever that environment's own observation
  type (the game is one of complete information, as for the planners and scripted drivers).
- **Network**: a multilayer perceptron, ``tanh`` after every layer, the last one included, so its
  output is a unit action in ``[-1, 1]^m`` (:func:`build_network`); acting evaluates the same
  layers in numpy (no torch call per step: a few microseconds).
- **Output**: mapped affinely to the control box (:func:`goop_env.actions.from_unit_action`),
  then given to the environment in its action type (:func:`goop_env.actions.control_as_action`).

A model that does not fit the scenario (feature size, control dimension or bounds) is refused with
a ``ValueError`` naming the file and both values; a model trained on another game than the
scenario (``scenario_spec`` differs) is warned about when loaded.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from goop_env.actions import control_as_action, from_unit_action
from goop_env.observations import KinematicsObservation

__all__ = ["FEATURES", "build_network", "save_model", "load_model", "layers_of", "Features", "DistilledPolicy", "make_distilled"]

FEATURES = "kinematics"  # the one input type of a distilled network


def build_network(obs_dim: int, act_dim: int, hidden: Sequence[int]) -> Any:
    """The network (``torch.nn.Sequential``): ``Linear`` layers of sizes ``hidden``, then one to
    ``act_dim``, each followed by ``tanh`` (a unit action)."""
    import torch

    layers: list[Any] = []
    sizes = [int(obs_dim), *(int(h) for h in hidden)]
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [torch.nn.Linear(a, b), torch.nn.Tanh()]
    layers += [torch.nn.Linear(sizes[-1], int(act_dim)), torch.nn.Tanh()]
    return torch.nn.Sequential(*layers)


def save_model(path: str | Path, network: Any, config: Mapping[str, Any]) -> Path:
    """Write ``network``'s weights to ``path`` (``.pt``) and ``config`` beside it (``.json``), each
    atomically; returns ``path``."""
    import torch

    from agents.learned import config_path
    from goop_env.files import atomic_output, atomic_write_text

    path = Path(path)
    buffer = io.BytesIO()  # (saved to a buffer: a file would name its temporary name inside the archive)
    torch.save({k: v.detach().cpu() for k, v in network.state_dict().items()}, buffer)
    with atomic_output(path) as tmp:
        tmp.write_bytes(buffer.getvalue())
    atomic_write_text(config_path(path), json.dumps(dict(config), indent=2) + "\n")
    return path


def load_model(path: str | Path) -> tuple[list[tuple[np.ndarray, np.ndarray]], dict[str, Any]]:
    """The layers ``[(W, b), ...]`` (numpy) of the distilled network at ``path`` and its config."""
    from agents.learned import config_path

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"distilled model file {str(path)!r} not found (train one with `goop distill`)")
    cfg_file = config_path(path)
    if not cfg_file.is_file():
        raise ValueError(f"distilled model {str(path)!r} has no config {str(cfg_file)!r} (written by `goop distill`)")
    try:
        config = json.loads(cfg_file.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"distilled model config {str(cfg_file)!r} is not valid JSON: {err}") from err
    import torch

    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a corrupt or foreign file: say which
        raise ValueError(f"cannot load distilled model {str(path)!r}: {err}") from err
    return layers_of(state), config


def layers_of(state: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """``[(W, b), ...]`` as float64 arrays from a :func:`build_network` ``state_dict``."""
    names = sorted({k.rsplit(".", 1)[0] for k in state}, key=lambda k: int(k.split(".")[0]))
    return [(np.asarray(state[f"{n}.weight"], dtype=float), np.asarray(state[f"{n}.bias"], dtype=float)) for n in names]


class Features:
    """The network's input for the agents of ``env``: their ``kinematics`` observation with
    ``n_slots`` slots, computed from ``env``'s current state (an observation type of its own, so
    the environment's observation type does not matter)."""

    def __init__(self, env: Any, n_slots: int = 5):
        self.env = env
        self.type = KinematicsObservation(n_slots)
        self.space = self.type.space(env)
        self.dim = int(self.space.shape[0])

    def __call__(self, agent: str) -> np.ndarray:
        return self.type.observe(self.env, agent)


class DistilledPolicy:
    """One agent of ``env`` driven by a distilled network (``layers`` ``[(W, b), ...]``, see
    :func:`load_model`; ``config`` its training config). Deterministic."""

    def __init__(self, env: Any, agent: str, path: str, layers: Sequence[tuple[np.ndarray, np.ndarray]],
                 config: Mapping[str, Any]):
        if agent not in env.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; expected one of {env.possible_agents}")
        self.env, self.agent, self.path, self.config = env, agent, str(path), dict(config)
        features = dict(self.config.get("features") or {})
        if features.get("type") != FEATURES:
            raise ValueError(f"distilled model {self.path!r}: features {features!r}, expected type {FEATURES!r}")
        self.features = Features(env, int(features.get("n_slots", 5)))
        self.layers = [(np.asarray(W, float), np.asarray(b, float)) for W, b in layers]
        self.low = np.asarray(env.model.control_low, dtype=float)
        self.high = np.asarray(env.model.control_high, dtype=float)
        _check_fit(env, agent, self.path, self.layers, self.features.dim, self.config)
        from agents.learned import warn_if_another_game

        warn_if_another_game(env, self.path, self.config, what="distilled model", command="goop distill")
        self.decisions = 0

    def reset(self, seed: int | None = None) -> None:
        self.decisions = 0  # deterministic: nothing to seed

    def unit_action(self, features: np.ndarray) -> np.ndarray:
        """The network's output (a unit action ``(m,)``) for one feature vector."""
        h = np.asarray(features, dtype=float)
        for W, b in self.layers:
            h = np.tanh(W @ h + b)
        return h

    def act(self, observation: Any) -> Any:
        """The network's action at the environment's current state, in its action type."""
        self.decisions += 1
        u = from_unit_action(self.unit_action(self.features(self.agent)), self.low, self.high)
        return control_as_action(self.env, self.agent, u)

    def stats(self) -> dict[str, Any]:
        return {"model": self.path, "decisions": self.decisions}


def make_distilled(env: Any, agents: list[str], option: str | None = None) -> dict[str, DistilledPolicy]:
    """Policy kind ``distilled``: ``option`` is the model path (``distilled:models/ambulance_distilled.pt``);
    the agents assigned to it share one loaded network."""
    if not option:
        raise ValueError(f"policy 'distilled' for agent(s) {agents} needs a model path: distilled:PATH")
    layers, config = load_model(option)
    return {a: DistilledPolicy(env, a, option, layers, config) for a in agents}


def _check_fit(env: Any, agent: str, path: str, layers: Sequence[tuple[np.ndarray, np.ndarray]], obs_dim: int,
               config: Mapping[str, Any]) -> None:
    """Refuse a network that does not fit ``env``: its input size, output size and the control
    bounds it was trained with."""
    if not layers:
        raise ValueError(f"distilled model {path!r} has no layers")
    m = env.model.control_dim
    n_in, n_out = layers[0][0].shape[1], layers[-1][0].shape[0]
    if n_in != obs_dim or n_out != m:
        raise ValueError(f"distilled model {path!r} does not fit scenario {env.base_scenario.name!r} (agent {agent!r}): "
                         f"network input {n_in}, output {n_out}; scenario features {obs_dim}, control dimension {m}")
    trained = config.get("control_low"), config.get("control_high")
    if trained[0] is not None and not (np.allclose(trained[0], env.model.control_low)
                                       and np.allclose(trained[1], env.model.control_high)):
        raise ValueError(f"distilled model {path!r} was trained with control bounds [{trained[0]}, {trained[1]}], but "
                         f"scenario {env.base_scenario.name!r} has [{env.model.control_low.tolist()}, "
                         f"{env.model.control_high.tolist()}]")

"""Stable-Baselines3 models behind the ``Policy`` protocol (policy kind ``sb3:PATH``).

``goop rollout --policy ambulance=sb3:models/ambulance_ppo.zip,car_0=scripted:yield,...`` loads
the model at ``PATH`` (written by ``goop train``) and acts with its deterministic action.

A model file ``X.zip`` comes with ``X.json`` (its training config, written by ``goop train``, see :mod:`goop.training`):
the algorithm, the observation normalisation statistics of training (``VecNormalize``; the
policy applies ``clip((obs - mean) / sqrt(var + eps), -clip, clip)``) and the control bounds
the unit actions were rescaled to. Without the JSON file the algorithm is read from the zip and
observations are used unnormalised.

Observations: a model trained on another observation type than the environment's (the config's
``observation``, e.g. ``kinematics`` while the game observes ``full`` for its planners) computes
its own from the environment's current state (the game is one of complete information: every
type is a view of the same joint state), with the same type and options as in training.

Actions: a model whose action space is the unit box ``[-1, 1]^m`` (the
:class:`~goop_env.wrappers.SingleAgentEnv` route) is rescaled to the scenario's control bounds
with :func:`~goop_env.actions.from_unit_action`; a model whose action space is the scenario's
control box itself (the SuperSuit parameter-sharing route) acts in control units directly;
either control is then given to the environment in its action type
(:func:`~goop_env.actions.control_as_action`). A model with discrete actions (DQN, or PPO on
the meta-actions) in an environment with the discrete meta-actions passes its action on as is;
in any other environment it executes its meta-actions with its own controller
(:class:`~goop_env.actions.OwnActions`, reset at the first action of every episode), as in
training.

A model whose observation or action space does not fit the scenario is refused with a
``ValueError`` naming the file and both shapes; a missing file with a ``ValueError`` naming it.
"""

from __future__ import annotations

import json
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from goop_env.actions import META_ACTIONS, OwnActions, control_as_action, from_unit_action
from goop_env.observations import make_observation
from goop_env.scenarios import game_differences

__all__ = ["ALGOS", "SB3Policy", "load_model", "model_file", "make_sb3", "config_path", "warn_if_another_game"]

# algorithm name -> SB3 class name
ALGOS = {"ppo": "PPO", "sac": "SAC", "dqn": "DQN"}


def config_path(model_path: str | Path) -> Path:
    """The training config JSON beside a model: ``models/ambulance_ppo.zip`` -> ``models/ambulance_ppo.json``
    (also for the distilled planner's ``.pt`` files, :mod:`agents.distilled`)."""
    path = Path(model_path)
    return path.with_suffix(".json") if path.suffix in (".zip", ".pt") else path.with_name(path.name + ".json")


def model_file(path: str | Path) -> Path:
    """The model file ``path`` names (``.zip`` may be left out); a missing one raises
    ``ValueError`` naming it. Cheap: nothing is loaded."""
    path = Path(path)
    if not path.is_file() and path.suffix != ".zip" and path.with_name(path.name + ".zip").is_file():
        path = path.with_name(path.name + ".zip")
    if not path.is_file():
        raise ValueError(f"sb3 model file {str(path)!r} not found (train one with `goop train`)")
    return path


def load_model(path: str | Path) -> tuple[Any, dict[str, Any]]:
    """Load the SB3 model at ``path`` (``.zip`` may be left out) and its config (``{}`` if none)."""
    path = model_file(path)
    config: dict[str, Any] = {}
    cfg_file = config_path(path)
    if not cfg_file.is_file():
        warnings.warn(f"sb3 model {str(path)!r} has no config {str(cfg_file)!r}: acting on unnormalised observations",
                      stacklevel=2)
    else:
        try:
            config = json.loads(cfg_file.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"sb3 model config {str(cfg_file)!r} is not valid JSON: {err}") from err
    algo = config.get("algo") or _algo_from_zip(path)
    if algo not in ALGOS:
        raise ValueError(f"sb3 model {str(path)!r}: unknown algorithm {algo!r}; expected one of {sorted(ALGOS)}")
    import stable_baselines3

    cls = getattr(stable_baselines3, ALGOS[algo])
    try:
        model = cls.load(str(path), device="cpu")
    except Exception as err:  # a corrupt or foreign zip: say which file
        raise ValueError(f"cannot load sb3 model {str(path)!r} as {ALGOS[algo]}: {err}") from err
    return model, config


class SB3Policy:
    """One agent driven by a loaded SB3 ``model`` (deterministic actions, in control units).

    ``model`` and ``config`` are shared between the agents built from the same file."""

    def __init__(self, env: Any, agent: str, path: str | Path, model: Any, config: dict[str, Any]):
        if agent not in env.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; expected one of {env.possible_agents}")
        self.agent, self.path, self.model, self.config = agent, str(path), model, config
        self.low = np.asarray(env.model.control_low, dtype=float)
        self.high = np.asarray(env.model.control_high, dtype=float)
        self.env = env
        # its own observation type when it learned on another one than the environment's
        trained = config.get("observation")
        self._observation = None
        if trained is not None and trained != getattr(getattr(env, "observation_type", None), "name", trained):
            self._observation = make_observation(trained)
            self._observation.space(env)
        # "unit", "control", "discrete" (the environment's meta-actions) or "own" (its own controller)
        self.actions = _check_spaces(env, agent, self.path, model, config, self._observation)
        self._own = OwnActions("discrete", env) if self.actions == "own" else None
        self._fresh = True
        self.unit_actions = self.actions == "unit"
        warn_if_another_game(env, self.path, config)
        norm = config.get("obs_normalization")
        self._mean = self._scale = None
        if norm:
            self._mean = np.asarray(norm["mean"], dtype=float)
            self._scale = 1.0 / np.sqrt(np.asarray(norm["var"], dtype=float) + float(norm["epsilon"]))
            self._clip = float(norm["clip"])
        self.decisions = 0

    def reset(self, seed: int | None = None) -> None:
        self.decisions = 0  # deterministic actions: nothing to seed
        self._fresh = True  # (own meta-actions: targets from the episode's first state)

    def model_input(self, observation: np.ndarray) -> np.ndarray:
        """What the model sees of the environment's ``observation``: its own observation type's,
        normalised with its statistics (``float32``, the model's observation shape)."""
        if self._observation is not None:
            observation = self._observation.observe(self.env, self.agent)
        obs = np.asarray(observation, dtype=float)
        if self._mean is not None:
            obs = np.clip((obs - self._mean) * self._scale, -self._clip, self._clip)
        return obs.astype(np.float32)

    def act(self, observation: np.ndarray) -> Any:
        """The model's deterministic action, as an action of the environment's action type."""
        action, _ = self.model.predict(self.model_input(observation), deterministic=True)
        self.decisions += 1
        if self.actions == "discrete":
            return np.int64(np.asarray(action).reshape(-1)[0])
        if self._own is not None:
            X = np.asarray(self.env.x, dtype=float).T[:, :, None]
            if self._fresh:
                self._own.reset(self.env, X)
                self._fresh = False
            return self._own.to_game(self.env, self.agent, np.asarray(action).reshape(1), X)[0]
        action = np.asarray(action, dtype=float).reshape(-1)
        u = from_unit_action(action, self.low, self.high) if self.unit_actions else np.clip(action, self.low, self.high)
        return control_as_action(self.env, self.agent, u)

    def stats(self) -> dict[str, Any]:
        return {"model": self.path, "algo": self.config.get("algo"), "decisions": self.decisions}


def make_sb3(env: Any, agents: list[str], option: str | None = None) -> dict[str, SB3Policy]:
    """Policy kind ``sb3``: ``option`` is the model path (``sb3:models/ambulance_ppo.zip``); the
    agents assigned to it share one loaded model."""
    if not option:
        raise ValueError(f"policy 'sb3' for agent(s) {agents} needs a model path: sb3:PATH")
    model, config = load_model(option)
    return {a: SB3Policy(env, a, option, model, config) for a in agents}


# -- helpers --------------------------------------------------------------------------------


def warn_if_another_game(env: Any, path: str, config: dict[str, Any], what: str = "sb3 model",
                          command: str = "goop train") -> None:
    """Warn when the model was trained on another game than ``env``'s scenario: the config
    records the scenario (``scenario_spec``, written by ``goop train`` and ``goop distill``), compared
    as games (``goop_env.scenarios.game_differences``: the planner defaults are not the game); models
    trained before it was recorded are warned about too, since the game may have changed since.
    ``what`` names the model in the warning, ``command`` the command that retrains it."""
    if not config:
        return
    spec, current = config.get("scenario_spec"), env.base_scenario.to_dict()
    if spec is None:
        warnings.warn(f"{what} {path!r} does not record the scenario it was trained on (trained by goop "
                      f"{config.get('goop_version', '?')}); the game may have changed since (road, limits, "
                      f"objectives): retrain it with `{command}`", stacklevel=3)
        return
    differing = game_differences(spec, current)
    if differing:
        warnings.warn(f"{what} {path!r} was trained on another game than scenario {current['name']!r}: "
                      f"fields {differing} differ; its behaviour here is not what it learned", stacklevel=3)



def _algo_from_zip(path: Path) -> str | None:
    """Guess the algorithm from the policy class recorded in an SB3 zip."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = archive.read("data").decode("utf-8", "replace")
    except (zipfile.BadZipFile, KeyError, OSError) as err:
        raise ValueError(f"{str(path)!r} is not an SB3 model zip: {err}") from err
    if "stable_baselines3.sac." in data:
        return "sac"
    if "stable_baselines3.dqn." in data:
        return "dqn"
    if '"clip_range"' in data:  # PPO's policy class is the shared ActorCriticPolicy; its clip range is its own
        return "ppo"
    return None


def _check_spaces(env: Any, agent: str, path: str, model: Any, config: dict[str, Any], observation: Any = None) -> str:
    """Refuse a model that does not fit ``env`` (observed through its own ``observation`` type
    when given); return what its actions are: ``"unit"`` (the unit box), ``"control"`` (the
    control box), ``"discrete"`` (the environment's discrete meta-actions) or ``"own"`` (the
    meta-actions through its own controller, in an environment of another action type)."""
    obs_shape = tuple(env.observation_space(agent).shape if observation is None else observation.space(env).shape)
    m_obs, m_act = model.observation_space, model.action_space
    env_act = env.action_space(agent)
    if hasattr(m_act, "n"):
        if int(m_act.n) == len(META_ACTIONS) and not hasattr(env_act, "n") and tuple(m_obs.shape) == obs_shape:
            return "own"
        if not (hasattr(env_act, "n") and int(env_act.n) == int(m_act.n)) or tuple(m_obs.shape) != obs_shape:
            raise ValueError(
                f"sb3 model {path!r} does not fit scenario {env.base_scenario.name!r} (agent {agent!r}): model observation "
                f"shape {tuple(m_obs.shape)}, {m_act.n} discrete actions; environment observation shape {obs_shape}, "
                f"action space {env_act}")
        return "discrete"
    act_space = _ControlBox(env.model)
    unit = m_act.shape == act_space.shape and np.allclose(m_act.low, -1.0) and np.allclose(m_act.high, 1.0)
    native = m_act.shape == act_space.shape and np.allclose(m_act.low, act_space.low) and np.allclose(m_act.high, act_space.high)
    if tuple(m_obs.shape) != obs_shape or not (unit or native):
        raise ValueError(
            f"sb3 model {path!r} does not fit scenario {env.base_scenario.name!r} (agent {agent!r}): model observation "
            f"shape {tuple(m_obs.shape)}, action shape {tuple(m_act.shape)} in [{m_act.low.tolist()}, {m_act.high.tolist()}]; "
            f"scenario observation shape {obs_shape}, action shape {tuple(act_space.shape)} "
            f"(unit box or [{act_space.low.tolist()}, {act_space.high.tolist()}])"
        )
    trained = config.get("control_low"), config.get("control_high")
    if unit and trained[0] is not None and not (
        np.allclose(trained[0], act_space.low) and np.allclose(trained[1], act_space.high)
    ):
        raise ValueError(
            f"sb3 model {path!r} was trained with control bounds [{trained[0]}, {trained[1]}], but scenario "
            f"{env.base_scenario.name!r} has [{act_space.low.tolist()}, {act_space.high.tolist()}]"
        )
    norm = config.get("obs_normalization")
    if norm and len(norm.get("mean", [])) != obs_shape[0]:
        raise ValueError(
            f"sb3 model config {str(config_path(path))!r}: observation normalisation has {len(norm['mean'])} values, "
            f"scenario observation shape is {obs_shape}"
        )
    return "unit" if unit and not native else "control"


class _ControlBox:
    """The model's control box, as the bounds a Box-action model is checked against."""

    def __init__(self, model: Any):
        self.low, self.high = np.asarray(model.control_low, float), np.asarray(model.control_high, float)
        self.shape = (model.control_dim,)

"""Gymnasium IDs of the single-agent learner views, registered on ``import goop`` (as
``import highway_env`` registers highway-env's)::

    import gymnasium
    import goop  # registers the IDs below

    env = gymnasium.make("goop/HighwayAmbulance-v1", others="car_0=scripted:yield,car_1=scripted:lane")
    vec = gymnasium.make_vec("goop/HighwayAmbulance-v1", num_envs=64)   # the batched GoopLearnerVecEnv
    # or without the import: gymnasium.make("goop:goop/HighwayAmbulance-v1"), which imports goop first

One ID per built-in scenario with a PettingZoo ID (``goop_env.REGISTERED_IDS``: ``goop/Highway-v1``
-> ``Highway``) and per agent of it: ``goop/<Scenario><Agent>-v<version>`` (the scenario's version) with the agent in CamelCase
(``goop/HighwayAmbulance-v1``, ``goop/HighwayCar0-v1``, ``goop/OvertakeK2Car1-v1``, ...;
:data:`GYMNASIUM_IDS`). The agent learns, every other agent follows ``others``:

- a policy name for all of them (``"scripted:yield"``), assignments
  (``"car_0=scripted:yield,car_1=lexibr"``), or a mapping ``{agent: policy name or built
  Policy}`` (:func:`agents.base.others_from`); also a callable ``others(game) -> {agent:
  Policy}`` building them for the view's :class:`~goop_env.env.GoopEnv`. Default: ``goop
  train``'s (``TrainConfig.others``, ``"scripted:yield"``);
- ``policy_options``: keyword options of the policy kinds (planner settings ``T``, ``L``, ...;
  scripted :class:`~agents.scripted.DriverConfig` fields).

Every other keyword is :class:`~goop_env.wrappers.SingleAgentEnv`'s (``perturb``,
``max_cycles``, ``render_mode``, ``observation``, ``action``, ``progress_shaping``,
``shaping_gamma``); an unknown one is a ``ValueError`` naming it and the valid ones.

``gymnasium.make`` gives a :class:`~goop_env.wrappers.SingleAgentEnv` (so
``gymnasium.make_vec(..., vectorization_mode="sync")`` and SB3's ``make_vec_env(ID, n_envs)``
give copies of it); ``gymnasium.make_vec(ID, num_envs=B)`` uses the vector entry point, the
batched :class:`~goop_env.vector.GoopLearnerVecEnv` (same keywords plus ``autoreset_mode``; the
other agents batched when all scripted, else per game, :func:`agents.base.batched_others_from`;
built policies drive one game and are refused there).
"""

from __future__ import annotations

import inspect
import re
from typing import Any, Mapping

__all__ = ["GYMNASIUM_IDS", "learner_env", "learner_vec_env", "register"]


def _ids() -> dict[str, tuple[str, str]]:
    from goop_env import REGISTERED_IDS
    from goop_env.scenarios import get_scenario

    out = {}
    for parallel_id, scenario in REGISTERED_IDS.items():
        base, version = parallel_id.split("/", 1)[1].rsplit("-v", 1)  # goop/Highway-v1 -> Highway, 1
        for agent in get_scenario(scenario).agents:
            out[f"goop/{base}{_camel(agent)}-v{version}"] = (scenario, agent)
    return out


def _camel(agent: str) -> str:
    return "".join(part[:1].upper() + part[1:] for part in re.split(r"[_\-]", agent))


GYMNASIUM_IDS: dict[str, tuple[str, str]] = _ids()
"""Gymnasium ID -> (scenario, learning agent)."""


def learner_env(scenario: str, agent: str, others: Any = None, *, policy_options: Mapping[str, Any] | None = None,
                **kwargs: Any):
    """The entry point of :data:`GYMNASIUM_IDS`: a :class:`~goop_env.wrappers.SingleAgentEnv`
    of ``agent`` on ``scenario``, the others following ``others`` (module docstring)."""
    from agents.base import others_from
    from goop_env.wrappers import SingleAgentEnv

    _check_kwargs(kwargs, SingleAgentEnv)
    built = others if callable(others) and not isinstance(others, Mapping) else others_from(
        _default_others() if others is None else others, agent, **dict(policy_options or {}))
    return SingleAgentEnv(scenario, agent, built, **kwargs)


def learner_vec_env(num_envs: int = 1, *, scenario: str, agent: str, others: Any = None,
                    policy_options: Mapping[str, Any] | None = None, **kwargs: Any):
    """The vector entry point of :data:`GYMNASIUM_IDS`: a batched
    :class:`~goop_env.vector.GoopLearnerVecEnv` of ``num_envs`` games (module docstring)."""
    from agents.base import batched_others_from
    from goop_env.vector import GoopLearnerVecEnv

    _check_kwargs(kwargs, GoopLearnerVecEnv)
    built = others if callable(others) and not isinstance(others, Mapping) else batched_others_from(
        _default_others() if others is None else others, agent, **dict(policy_options or {}))
    return GoopLearnerVecEnv(scenario, agent, built, num_envs, **kwargs)


def register() -> None:
    """Register :data:`GYMNASIUM_IDS` with Gymnasium (once; ``import goop`` calls it)."""
    import gymnasium

    for env_id, (scenario, agent) in GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="goop.registration:learner_env",
                               vector_entry_point="goop.registration:learner_vec_env",
                               kwargs={"scenario": scenario, "agent": agent})


# -- helpers --------------------------------------------------------------------------------


def _default_others() -> str:
    from goop.training import TrainConfig

    return TrainConfig.others


def _check_kwargs(kwargs: Mapping[str, Any], cls: type) -> None:
    valid = [name for name in inspect.signature(cls).parameters if name not in ("scenario", "agent", "others")]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for {cls.__name__}; expected others, policy_options or one of "
                         f"{valid}")

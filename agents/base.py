"""The ``Policy`` protocol every agent (scripted, planner, learned) acts through, and the
resolution of policy names (``"scripted:yield"``, ``"lexibr"``, ``"sb3:PATH"``, ...) into policies.

A policy drives one agent of one environment::

    policy.reset(seed)              # at the start of every episode
    action = policy.act(obs)        # every step: obs is that agent's observation

Optional hooks a policy may define (the rollout loop records / draws them when present):

- ``stats() -> dict``: JSON-serialisable statistics of the episode so far (planner timings ...);
- ``overlays() -> dict``: ``{"plans": {agent: (T, 2) positions}, "predictions": {...}}`` to draw.

A *policy kind* is a factory ``make(env, agents, option, **options) -> dict[agent, Policy]`` that
builds the policies of every agent assigned to it in one call, so that a planner serving several
agents can share one computation between them. Kinds register in :data:`POLICY_KINDS`.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy", "POLICY_KINDS", "register_kind", "make_policies", "parse_assignments"]


@runtime_checkable
class Policy(Protocol):
    """Chooses the controls of one agent from its observations."""

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (``seed`` seeds any randomness of the policy)."""

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The control for this step, shape ``(m,)``, from the agent's observation."""


PolicyKind = Callable[..., dict[str, Policy]]

# kind name -> "module:function" (imported on first use, so that e.g. CasADi or torch are only
# loaded when a policy needs them)
POLICY_KINDS: dict[str, str | PolicyKind] = {
    "scripted": "agents.scripted:make_scripted",
    "sb3": "agents.learned:make_sb3",
    "lexibr": "agents.lexibr:make_lexibr",
    "baseline": "agents.baseline:make_baseline",
}


def register_kind(name: str, factory: str | PolicyKind) -> None:
    """Register a policy kind ``name`` (a factory, or its ``"module:function"`` path)."""
    POLICY_KINDS[name] = factory


def _factory(kind: str) -> PolicyKind:
    if kind not in POLICY_KINDS:
        raise ValueError(f"unknown policy {kind!r}; expected one of {sorted(POLICY_KINDS)}")
    factory = POLICY_KINDS[kind]
    if isinstance(factory, str):
        module, _, function = factory.partition(":")
        factory = getattr(importlib.import_module(module), function)
        POLICY_KINDS[kind] = factory
    return factory


def parse_assignments(text: str, agents: list[str]) -> dict[str, str]:
    """Parse ``"all=lexibr"`` or ``"ambulance=lexibr,car_0=scripted:yield,car_1=scripted:lane"``
    into ``{agent: policy}``. ``all=`` sets every agent not named otherwise; an agent left
    without a policy, or an unknown agent, raises ``ValueError``."""
    out: dict[str, str] = {}
    default = None
    for item in filter(None, (part.strip() for part in text.split(","))):
        agent, sep, policy = item.partition("=")
        agent, policy = agent.strip(), policy.strip()
        if not sep or not agent or not policy:
            raise ValueError(f"policy assignment {item!r} must look like AGENT=POLICY (or all=POLICY)")
        if agent == "all":
            default = policy
        elif agent not in agents:
            raise ValueError(f"unknown agent {agent!r} in policy assignment; expected one of {agents} or 'all'")
        else:
            out[agent] = policy
    for agent in agents:
        if agent not in out:
            if default is None:
                raise ValueError(f"no policy for agent {agent!r}; add {agent}=POLICY or all=POLICY")
            out[agent] = default
    return out


def make_policies(env: Any, assignments: Mapping[str, str], **options: Any) -> dict[str, Policy]:
    """Build ``{agent: Policy}`` for ``env`` from ``{agent: "kind[:option]"}``.

    Agents assigned the same ``kind:option`` are built together by that kind's factory (one
    shared planner for all of them). ``options`` (e.g. planner settings) go to every factory,
    which ignores those that are not its own."""
    groups: dict[str, list[str]] = {}
    for agent, spec in assignments.items():
        if agent not in env.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; expected one of {env.possible_agents}")
        if not isinstance(spec, str) or not spec:
            raise ValueError(f"policy for agent {agent!r} must be a non-empty string, got {spec!r}")
        groups.setdefault(spec, []).append(agent)
    policies: dict[str, Policy] = {}
    for spec, agents in groups.items():
        kind, _, option = spec.partition(":")
        policies.update(_factory(kind)(env, agents, option or None, **options))
    return policies

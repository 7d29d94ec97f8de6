"""The resolution of policy names (``"scripted:yield"``, ``"lexibr"``, ``"sb3:PATH"``, ...) into
policies that follow the :class:`~goop_env.policy.Policy` protocol (``reset(seed)``,
``act(observation)``; optional ``stats()`` and ``overlays()``).

A *policy kind* is a factory ``make(env, agents, option, **options) -> dict[agent, Policy]`` that
builds the policies of every agent assigned to it in one call, so that a planner serving several
agents can share one computation between them. Kinds register in :data:`POLICY_KINDS` (a
:class:`PolicyKind` each, :func:`register_kind`): the factory and, for a kind that can drive every
other agent of a batched learner view at once, its batched builder. A factory states the keyword
options it takes in an ``options`` attribute (a set of names; else its keyword parameters are
taken): :func:`make_policies` gives each factory only its own options and refuses an option no
kind takes (a typo) with a ``ValueError`` naming it and the valid ones.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from goop_env.policy import Policy

__all__ = ["Policy", "PolicyKind", "POLICY_KINDS", "register_kind", "make_policies", "parse_assignments", "as_assignments",
           "split_teams", "others_from", "batched_others_from", "kind_options"]


Factory = Callable[..., dict[str, Policy]]


@dataclass(frozen=True)
class PolicyKind:
    """The registry entry of a policy kind. ``factory``: ``make(env, agents, option, **options)
    -> {agent: Policy}``. ``batched`` (None: the kind has none): ``batched(learner, assignments,
    **options) -> goop_env.vector.OthersBuilder``, the drivers of every agent but ``learner`` of
    a batched learner view at once, from assignments text naming only this kind. Each is a
    callable or its ``"module:function"`` path, imported on first use (so that e.g. CasADi or
    torch are only loaded when a policy needs them)."""

    factory: str | Factory
    batched: str | Callable[..., Any] | None = None


POLICY_KINDS: dict[str, PolicyKind] = {
    "scripted": PolicyKind("agents.scripted:make_scripted", batched="agents.scripted:batched_scripted"),
    "sb3": PolicyKind("agents.learned:make_sb3"),
    "distilled": PolicyKind("agents.distilled:make_distilled"),
    "lexibr": PolicyKind("agents.lexibr:make_lexibr"),
    "baseline": PolicyKind("agents.baseline:make_baseline"),
}


def register_kind(name: str, factory: str | Factory, batched: str | Callable[..., Any] | None = None) -> None:
    """Register a policy kind ``name`` (:class:`PolicyKind`: its factory and, if it has one, its
    batched builder, each a callable or its ``"module:function"`` path)."""
    POLICY_KINDS[name] = PolicyKind(factory, batched)


def as_assignments(text: str) -> str:
    """``text`` as assignments for :func:`parse_assignments`: one policy name for every agent
    (``"scripted:yield"`` -> ``"all=scripted:yield"``) or assignments as given."""
    return text if "=" in text else f"all={text}"


def split_teams(text: str) -> list[str]:
    """Several teams of policy assignments separated by ``;`` (``"car_0=lexibr,car_1=lexibr;
    scripted:yield"``) -> their texts, stripped, empty ones dropped."""
    return [t.strip() for t in text.split(";") if t.strip()]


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
    shared planner for all of them). ``options`` (e.g. planner settings; None values mean "the
    default" and are dropped) go to the factories that take them; an option that no registered
    kind takes raises ``ValueError``."""
    options = {k: v for k, v in options.items() if v is not None}
    if options:
        valid = set().union(*(kind_options(kind) for kind in POLICY_KINDS))
        unknown = sorted(set(options) - valid)
        if unknown:
            raise ValueError(f"unknown policy option(s) {unknown}; the policy kinds take {sorted(valid)}")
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
        own = kind_options(kind)
        policies.update(_factory(kind)(env, agents, option or None, **{k: v for k, v in options.items() if k in own}))
    return policies


def kind_options(kind: str) -> frozenset[str]:
    """The keyword options the factory of policy kind ``kind`` takes."""
    factory = _factory(kind)
    declared = getattr(factory, "options", None)
    if declared is not None:
        return frozenset(declared)
    parameters = list(inspect.signature(factory).parameters.values())[3:]  # after env, agents, option
    return frozenset(p.name for p in parameters if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD))


def others_from(spec: str | Mapping[str, Any], learner: str, **options: Any) -> Callable[[Any], dict[str, Policy]]:
    """A builder of the policies of every agent but ``learner``, from policy names: ``spec`` is
    one policy for all of them (``"scripted:yield"``), assignments
    (``"car_0=scripted:yield,car_1=lexibr"``) or a mapping ``{agent: policy name or built
    Policy}`` (a built policy is used as given: one that reads its environment, as scripted
    drivers and planners do, must have been built for the learner view's game; pass a callable
    ``others(game)`` to the view instead). It is what :class:`~goop_env.wrappers.SingleAgentEnv`
    takes as ``others``."""
    text, built = _split_others(spec, learner)

    def build(game: Any) -> dict[str, Policy]:
        agents = [a for a in game.possible_agents if a != learner and a not in built]
        named = make_policies(game, parse_assignments(text, agents), **options) if agents else {}
        return {**built, **named}

    return build


def batched_others_from(spec: str | Mapping[str, str], learner: str, **options: Any) -> Any:
    """The other agents of a batched learner view (:class:`goop_env.vector.GoopLearnerVecEnv`)
    from policy names, as :func:`others_from` (a mapping holds names only: a built policy drives
    one game): when every other agent is of one kind that has a batched builder
    (:class:`PolicyKind`; ``"scripted"``, ``"scripted:yield"``,
    ``"car_0=scripted:yield,car_1=scripted:lane"``: :class:`agents.scripted.BatchedScriptedDrivers`)
    they are driven by it; anything else runs per game (the slow path,
    :class:`goop_env.vector.per_env`)."""
    text, built = _split_others(spec, learner)
    if built:
        raise ValueError(f"policies for agent(s) {sorted(built)} of a batched learner view must be policy names "
                         "(a built policy drives one game), got " + ", ".join(f"{a}={p!r}" for a, p in built.items()))
    kinds = {policy.partition(":")[0] for policy in _assigned(text)}
    kind = kinds.pop() if len(kinds) == 1 else None
    batched = POLICY_KINDS[kind].batched if kind in POLICY_KINDS else None
    if batched is not None:
        own = kind_options(kind)
        return _resolve(batched)(learner, text, **{k: v for k, v in options.items() if v is not None and k in own})
    from goop_env.vector import per_env

    return per_env(others_from(text, learner, **options))


def _split_others(spec: str | Mapping[str, Any], learner: str) -> tuple[str, dict[str, Policy]]:
    """``spec`` of :func:`others_from` as assignments text (``all=`` for one policy) and the
    built policies it names."""
    if isinstance(spec, str):
        return as_assignments(spec), {}
    if not isinstance(spec, Mapping):
        raise ValueError(f"others must be a policy name, AGENT=POLICY,... or a mapping agent -> policy, got {spec!r}")
    if learner in spec:
        raise ValueError(f"others names the learner {learner!r} itself; give the policies of the other agents")
    for agent, policy in spec.items():
        if not (isinstance(policy, str) and policy) and not isinstance(policy, Policy):
            raise ValueError(f"policy for agent {agent!r} must be a policy name or have act() and reset(), got {policy!r}")
    text = ",".join(f"{a}={p}" for a, p in spec.items() if isinstance(p, str))
    return text, {a: p for a, p in spec.items() if not isinstance(p, str)}


def _assigned(text: str) -> list[str]:
    """The policy names of assignments text (``"all=X"`` or ``"a=X,b=Y"``)."""
    return [item.partition("=")[2].strip() for item in text.split(",") if item.strip()]


def _factory(kind: str) -> Factory:
    if kind not in POLICY_KINDS:
        raise ValueError(f"unknown policy {kind!r}; expected one of {sorted(POLICY_KINDS)}")
    return _resolve(POLICY_KINDS[kind].factory)


def _resolve(target: str | Callable[..., Any]) -> Callable[..., Any]:
    """A registered callable, imported from its ``"module:function"`` path if it is one."""
    if not isinstance(target, str):
        return target
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)

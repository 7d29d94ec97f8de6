"""Behaviour cloning and DAgger of a scripted driver into a fresh PPO policy before training
(``goop train --bc-expert``): a warm start for a task whose first successes are too rare for PPO
to find (docs/learning.md#research).

Round 0: the driver (a batched scripted driver of the learner, e.g. ``scripted:overtake``) drives
the learner in the training games themselves for ``steps`` learner steps. Each of ``rounds``
DAgger rounds: the policy (its mean) drives another ``steps`` and the driver labels every state it
visits (a scripted driver reads the game's state, so it can label any). After every round the
policy's mean is fitted to the driver's unit actions over all the states so far (mean squared
error, ``epochs`` passes; observations normalised by the ``VecNormalize`` statistics, which the
collection warms up), and its value to the discounted (normalised) returns of the episodes that
finished within a round. At the end the policy's standard deviation is set to ``std``: the
exploration PPO starts with.

Among partners (``goop train --bc-partners``, :func:`dagger_among`), after training: DAgger of the
same driver in single games where the other vehicles are other policies than the batched
drivers can be (planner cars, learned cars), and among the training cars, whose labels keep what
the policy does there (without them it forgets it: docs/learning.md). Round 0: the driver drives;
each later round the policy does; the driver labels every state; after every round the policy's
mean is fitted to all the labels so far, on its own observation and normalisation
(:meth:`agents.learned.SB3Policy.model_input`). It teaches a policy cloned against one kind of
partner the states another kind leads it into (docs/learning.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CloneReport", "PartnerReport", "PARTNER_SEED", "clone_expert", "dagger_among", "expert_behaviour"]

PARTNER_SEED = 5_000  # the first variation of the games among partners (--seed S: from PARTNER_SEED + S)


@dataclass
class CloneReport:
    """What :func:`clone_expert` did: samples fitted, the fresh policy's action loss and the final
    losses, the expert's own success rate over the episodes it finished, and the wall time [s]."""

    expert: str
    samples: int
    rounds: int
    episodes: int
    expert_success: float
    initial_action_loss: float
    action_loss: float
    value_loss: float
    std: float
    wall_time: float


@dataclass
class PartnerReport:
    """What :func:`dagger_among` did: the teams of other vehicles (policy assignments), the rounds
    and the episodes per team and round, the samples fitted, the last action loss, per team the
    rates of success and crashes (any vehicle) of the episodes the policy drove in the last
    round (the driver's own in round 0 when there was none after), the variations played
    (``first_seed`` ..) and the wall time [s]."""

    expert: str
    teams: list[str]
    rounds: int
    episodes: int
    samples: int
    action_loss: float
    last_round: dict[str, dict[str, float]]
    first_seed: int
    wall_time: float


def expert_behaviour(spec: str) -> str:
    """The scripted behaviour of an expert policy name (``"scripted:overtake"`` -> ``"overtake"``);
    a ``ValueError`` naming it for any other kind."""
    from agents.scripted import BEHAVIOURS, scripted_behaviour

    behaviour = scripted_behaviour(spec)
    if behaviour not in BEHAVIOURS:
        raise ValueError(f"--bc-expert {spec!r}: expected a scripted driver, scripted:BEHAVIOUR with BEHAVIOUR one "
                         f"of {BEHAVIOURS}")
    return behaviour


def clone_expert(model: Any, venv: Any, agent: str, expert: str, steps: int, epochs: int, std: float,
                 rounds: int = 0, batch_size: int = 512, learning_rate: float = 1e-3) -> CloneReport:
    """Fit ``model`` (a fresh SB3 PPO with unit actions on ``venv``, a ``VecNormalize`` over
    :func:`goop_env.vector.sb3_vec_env`) to the scripted ``expert`` driving ``agent`` (module
    docstring): ``steps`` learner steps per round (over all the games), ``rounds`` DAgger rounds
    after the driver's own, ``epochs`` passes after each, minibatches of ``batch_size``, Adam at
    ``learning_rate``. The model's value and policy networks are trained in place."""
    from agents.scripted import BatchedScriptedDrivers

    start = time.perf_counter()
    game = venv.venv.learner.game
    drivers = BatchedScriptedDrivers(game, [agent], expert_behaviour(expert))
    gamma = float(model.gamma)
    raw, actions, returns, finished, successes = [], [], [], [], []
    for round_ in range(rounds + 1):  # round 0: the expert drives; then the policy, the expert labels
        r_raw, r_actions, r_returns, r_finished, r_successes = _collect(
            venv, game, drivers, agent, steps, None if round_ == 0 else model, gamma)
        for kept, new in zip((raw, actions, returns, finished), (r_raw, r_actions, r_returns, r_finished)):
            kept.append(new)
        if round_ == 0:
            successes = r_successes
            initial = _action_loss(model, venv.normalize_obs(r_raw).astype(np.float32), r_actions)
        action_loss, value_loss = _fit(model, venv.normalize_obs(np.concatenate(raw)).astype(np.float32),
                                       np.concatenate(actions), np.concatenate(returns), np.concatenate(finished),
                                       epochs, batch_size, learning_rate)
    import torch as th

    with th.no_grad():
        model.policy.log_std.fill_(math.log(std))
    venv.reset()
    return CloneReport(expert=expert, samples=sum(len(r) for r in raw), rounds=rounds, episodes=len(successes),
                       expert_success=float(np.mean(successes)) if successes else math.nan,
                       initial_action_loss=initial, action_loss=action_loss, value_loss=value_loss, std=std,
                       wall_time=time.perf_counter() - start)


def _collect(venv: Any, game: Any, drivers: Any, agent: str, steps: int, actor: Any, gamma: float):
    """``steps`` learner steps driven by ``actor`` (a model, deterministic) or by the expert
    (None), labelled by the expert: raw observations, expert actions, returns, whether each
    step's episode finished, and the finished episodes' successes."""
    raw, actions, rewards, dones, successes = [], [], [], [], []
    observation = venv.reset()
    drivers.reset()
    for _ in range(max(1, steps // venv.num_envs)):
        raw.append(venv.get_original_obs().copy())
        label = np.clip(drivers(game)[agent], -1.0, 1.0).astype(np.float32)
        act = label if actor is None else actor.predict(observation, deterministic=True)[0]
        observation, reward, done, infos = venv.step(act)
        drivers.reset(game.last_reset)
        actions.append(label)
        rewards.append(reward)
        dones.append(done)
        successes += [bool(infos[g]["is_success"]) for g in np.flatnonzero(done)]
    returns, finished = _returns(np.array(rewards), np.array(dones), gamma)
    return np.concatenate(raw), np.concatenate(actions), returns.reshape(-1), finished.reshape(-1), successes


def _action_loss(model: Any, observations: np.ndarray, actions: np.ndarray) -> float:
    """The mean squared error of the policy's mean to ``actions``."""
    import torch as th

    with th.no_grad():
        mean = model.policy.get_distribution(th.as_tensor(observations)).distribution.mean
    return float(((mean - th.as_tensor(actions)) ** 2).mean())


def _fit(model: Any, observations: np.ndarray, actions: np.ndarray, returns: np.ndarray | None,
         finished: np.ndarray | None, epochs: int, batch_size: int, learning_rate: float,
         seed: int | None = None) -> tuple[float, float]:
    """Fit the policy's mean to ``actions`` and its value to ``returns`` (where ``finished``; None:
    the mean only); the last minibatch's losses. Minibatches drawn with ``seed`` (default: the
    model's)."""
    import torch as th

    policy = model.policy
    obs_t, act_t = th.as_tensor(observations), th.as_tensor(actions)
    values_too = returns is not None
    if values_too:
        ret_t, fin_t = th.as_tensor(returns, dtype=th.float32), th.as_tensor(finished)
    optimiser = th.optim.Adam(policy.parameters(), lr=learning_rate)
    generator = np.random.default_rng(model.seed if seed is None else seed)
    action_loss = value_loss = math.nan
    for _ in range(epochs):
        order = generator.permutation(len(observations))
        for chunk in np.array_split(order, max(1, len(order) // batch_size)):
            idx = th.as_tensor(chunk)
            features = policy.extract_features(obs_t[idx], policy.pi_features_extractor)
            latent_pi, latent_vf = policy.mlp_extractor(features)
            loss_pi = ((policy.action_net(latent_pi) - act_t[idx]) ** 2).mean()
            loss_vf = th.zeros(())
            if values_too:
                keep = fin_t[idx]
                values = policy.value_net(latent_vf).squeeze(-1)
                if bool(keep.any()):
                    loss_vf = ((values[keep] - ret_t[idx][keep]) ** 2).mean()
            optimiser.zero_grad()
            (loss_pi + 0.5 * loss_vf).backward()
            optimiser.step()
            action_loss, value_loss = float(loss_pi.detach()), float(loss_vf.detach())
    return action_loss, value_loss


def _returns(rewards: np.ndarray, dones: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Discounted returns ``(T, B)`` of rewards ``(T, B)`` with episode ends ``dones``, and whether
    each step's episode finished within the collection (only those have a return)."""
    returns, finished = np.zeros_like(rewards, dtype=np.float64), np.zeros(rewards.shape, dtype=bool)
    running, ended = np.zeros(rewards.shape[1]), np.zeros(rewards.shape[1], dtype=bool)
    for t in range(len(rewards) - 1, -1, -1):
        running = np.where(dones[t], 0.0, gamma * running) + rewards[t]
        ended = ended | dones[t]
        returns[t], finished[t] = running, ended
    return returns, finished


def dagger_among(model: Any, policy_config: dict[str, Any], scenario: Any, agent: str, expert: str,
                 teams: list[str], rounds: int, episodes: int, first_seed: int, epochs: int = 10,
                 batch_size: int = 512, learning_rate: float = 1e-4) -> PartnerReport:
    """DAgger of the scripted ``expert`` driving ``agent`` into ``model`` (an SB3 model with unit
    actions acting as ``policy_config`` says: its observation type and normalisation) in single
    games of ``scenario`` among each of ``teams`` (the other vehicles' policies, as
    ``goop train --others`` takes them): ``episodes`` per team and round, round 0 driven by the
    expert, ``rounds`` more by the policy (module docstring); the variations ``first_seed``, ...
    in turn. Only the policy's mean is fitted (``epochs`` passes of Adam at ``learning_rate``)."""
    from agents.base import others_from
    from agents.learned import SB3Policy
    from agents.scripted import ScriptedDriver
    from goop.episodes import play
    from goop_env.env import GoopEnv

    start = time.perf_counter()
    inputs: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    games = []
    for team in teams:
        env = GoopEnv(scenario, perturb=True)
        learner = SB3Policy(env, agent, "(training)", model, policy_config)
        if not learner.unit_actions:
            raise ValueError(f"--bc-partners needs a policy with unit actions, got {learner.actions!r}")
        driver = _Labelled(learner, ScriptedDriver(env, agent, expert_behaviour(expert)), inputs, labels)
        games.append((team, env, {agent: driver, **others_from(team, agent)(env)}))
    seed, last, loss = first_seed, {}, math.nan
    for round_ in range(rounds + 1):
        for team, env, policies in games:
            policies[agent].expert_drives = round_ == 0
            played = list(play(env, policies, range(seed, seed + episodes), perturb=True))
            seed += episodes
            last[team] = {"success_rate": float(np.mean([e.outcome[agent] == "success" for e in played])),
                          "crash_rate": float(np.mean([e.crashed for e in played])),
                          "episodes": len(played), "driver": "expert" if round_ == 0 else "policy"}
        loss, _ = _fit(model, np.asarray(inputs, np.float32), np.asarray(labels, np.float32), None, None, epochs,
                       batch_size, learning_rate, seed=round_)
    return PartnerReport(expert=expert, teams=list(teams), rounds=rounds, episodes=episodes, samples=len(inputs),
                         action_loss=loss, last_round=last, first_seed=first_seed,
                         wall_time=time.perf_counter() - start)


class _Labelled:
    """The learner while collecting among partners: at every step what its model sees and the
    expert's action (as a unit action) are recorded; the expert's action is executed
    (``expert_drives``) or the model's. The expert is a single-game scripted driver, whose
    actions are controls (the environment's continuous actions)."""

    def __init__(self, learner: Any, expert: Any, inputs: list, labels: list):
        self.learner, self.expert, self.inputs, self.labels = learner, expert, inputs, labels
        self.expert_drives = True

    def reset(self, seed: int | None = None) -> None:
        self.learner.reset(seed)
        self.expert.reset(seed)

    def act(self, observation: Any) -> Any:
        from goop_env.actions import to_unit_action

        action = self.expert.act(observation)
        self.inputs.append(self.learner.model_input(observation))
        self.labels.append(np.clip(to_unit_action(np.asarray(action, float), self.learner.low, self.learner.high),
                                   -1.0, 1.0))
        return action if self.expert_drives else self.learner.act(observation)

"""Distilling the lexicographic planner into a network (``goop distill``): behaviour cloning, then DAgger.

    goop distill --scenario highway --agent ambulance --others car_0=scripted:yield,car_1=scripted:lane \\
        --perturb --output models/ambulance_distilled.pt

The **teacher** (``--teacher``, default ``lexibr``) drives ``--agent`` through the ``Policy`` API
with the turn length ``--teacher-turn-length`` (default 1): it re-plans at every step, so its
action at any state is a fresh decision stage from that state (warm-started, as in closed loop,
from its plan at the previous step of the same episode). The other agents follow ``--others``
(built with their own defaults: a planner among them keeps the scenario's turn length); several
alternatives separated by ``;`` are taken in turn, episode ``j`` of the run playing alternative
``j mod n`` (e.g. scripted cars in one episode, planner cars in the next).
The **student** (:mod:`agents.distilled`) sees the agent's ``kinematics`` observation
(``--n-slots``) and outputs a unit action; the loss is the mean squared error to the teacher's
action mapped to ``[-1, 1]`` (:func:`goop_env.actions.to_unit_action`).

**Parameter sharing**: ``--agent car_0,car_1`` trains one network for several agents: the teacher
is one policy for all of them (one planner: IBR among them), every agent's (features, teacher
action) is a sample of the same data set, and the network drives all of them. The kinematics
features are ego-relative in the ego's lane frame, so a car driving -x sees the road as one
driving +x does.

Rounds (Ross, Gordon & Bagnell 2011):

0. **behaviour cloning**: ``--bc-episodes`` episodes driven by the teacher; every step's
   (features, teacher action) is a sample; the network is trained for ``--epochs`` passes;
1. ... ``--dagger-iterations`` **DAgger**: ``--dagger-episodes`` episodes driven by the network
   of the previous round (at each step, with probability ``--beta``, the teacher's action is
   executed instead), every visited state labelled with the teacher's action; the samples are
   added to all earlier ones and the network is trained again on the aggregate (``--epochs``
   passes, continuing from its weights and its Adam state).

Then ``--final-episodes`` episodes of the final network alone. Every episode of every round has
its own seed, ``--seed``, ``--seed + 1``, ... (with ``--perturb`` its own Monte Carlo
variation), all below :data:`goop.evaluation.HELD_OUT_SEED`, so ``goop evaluate --seed 10000``
measures on variations never trained on. Every option is checked, and the teacher and the other
policies built, before anything is written. Written:

- ``--output`` (``.pt``): the final network's weights; beside it the ``.json`` config: the
  scenario (``scenario_spec``, warned about when the model is loaded into another game), agent,
  teacher and its options, others, features, layer sizes, control bounds, seeds, the per-round
  history (samples, training loss, goal, collision and crash rates of the episodes each round collected,
  with the policy that drove them, collection and fitting wall times), the total wall time, the
  goop version and the command line;
- with ``--checkpoint-folder``: ``round_<i>.pt`` and ``.json`` after every round (``round_0`` is
  behaviour cloning alone), each loadable as ``distilled:PATH``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from goop.configs import flag as _flag, replay_command
from goop.runs import Run, check_integers, check_seed, check_seeds, threads_flag
from goop.scenarios import resolve_scenario

__all__ = ["DistillConfig", "FLAGS", "distill", "command_line", "parse_hidden"]


@dataclass
class DistillConfig:
    """What ``goop distill`` trains: every field is a flag ``--field-name``."""

    scenario: str = _flag("highway", "built-in scenario name or TOML file")
    agent: str = _flag("ambulance", "the agent the network drives, or several separated by commas (car_0,car_1): "
                       "one network shared by all of them (parameter sharing; the teacher plans for all of them)")
    teacher: str = _flag("lexibr", "the teacher's policy (lexibr, lexibr:ipopt, ...)")
    teacher_turn_length: int = _flag(1, "the teacher's turn length T_l [steps] while labelling (1: a fresh "
                                     "decision stage at every labelled state)", int)
    others: str = _flag("car_0=scripted:yield,car_1=scripted:lane", "policies of the other agents: one for all "
                        "(scripted:yield) or AGENT=POLICY,...; alternatives separated by ';' are played in turn, "
                        "one per episode")
    output: str = _flag("models/ambulance_distilled.pt", "the model file (.pt); its config goes beside it (.json)")
    checkpoint_folder: str | None = _flag(None, "also write round_<i>.pt/.json after every round here "
                                          "(round_0: behaviour cloning only)")
    seed: int = _flag(0, "seed of the first episode (episode j of the whole run uses seed + j) and of the "
                      "network", int)
    perturb: bool = _flag(False, "Monte Carlo variations of the initial states")
    bc_episodes: int = _flag(200, "teacher episodes of behaviour cloning", int)
    dagger_iterations: int = _flag(4, "DAgger rounds after behaviour cloning (0: behaviour cloning only)", int)
    dagger_episodes: int = _flag(100, "episodes per DAgger round, driven by the network of the round before", int)
    beta: float = _flag(0.0, "probability that the teacher's action is executed at a step of a DAgger episode", float)
    final_episodes: int = _flag(20, "episodes of the final network alone, for the config's history (0: none)", int)
    epochs: int = _flag(30, "passes over all samples after every round", int)
    batch_size: int = _flag(256, "minibatch size", int)
    learning_rate: float = _flag(1e-3, "Adam learning rate", float)
    hidden: str = _flag("128,128", "hidden layer sizes, comma-separated")
    n_slots: int = _flag(5, "other-vehicle slots of the kinematics features", int)
    threads: int = threads_flag()
    overwrite: bool = _flag(False, "replace an existing model (and config, and checkpoints)", replay=False)
    quiet: bool = _flag(False, "no progress bar or round lines", replay=False)


FLAGS = [f for f in fields(DistillConfig) if f.metadata]


def command_line(config: DistillConfig) -> str:
    """The ``goop distill`` command that reproduces ``config``."""
    return replay_command("goop distill", config, FLAGS)


def parse_hidden(text: str) -> tuple[int, ...]:
    """``"128,128"`` -> ``(128, 128)``; ``ValueError`` naming ``--hidden`` and the value otherwise."""
    try:
        sizes = tuple(int(part) for part in str(text).split(","))
    except ValueError:
        sizes = ()
    if not sizes or any(s < 1 for s in sizes):
        raise ValueError(f"--hidden must be positive layer sizes separated by commas (e.g. 128,128), got {text!r}")
    return sizes


def distill(config: DistillConfig) -> tuple[Path, dict[str, Any]]:
    """Train as ``config`` says (module docstring); return the model's path and its config dict."""
    from agents.base import as_assignments, make_policies, parse_assignments, split_teams
    from agents.distilled import DistilledPolicy, FEATURES, Features, build_network, layers_of, save_model
    from agents.learned import config_path
    from goop.commands.common import check_output_path
    from goop_env.env import GoopEnv

    hidden = _validate(config)
    scenario = resolve_scenario(config.scenario)
    learners = _learners(config.agent, list(scenario.agents))
    output = Path(config.output)
    checkpoints = Path(config.checkpoint_folder) if config.checkpoint_folder else None
    rounds = 1 + config.dagger_iterations
    targets = [output] + ([checkpoints / f"round_{i}.pt" for i in range(rounds)] if checkpoints else [])
    for target in targets:
        check_output_path(target, "distilled model", (".pt",))  # a .pt file name in a writable folder
    run = Run(command_line(config), [p for target in targets for p in (target, config_path(target))],
              overwrite=config.overwrite, threads=config.threads, what="a distilled model",
              instead="--output / --checkpoint-folder")
    if checkpoints is not None and checkpoints.exists() and not checkpoints.is_dir():
        raise ValueError(f"--checkpoint-folder {str(checkpoints)!r} is not a folder")
    # the teacher and the others are built (planner problems compiled) before anything is written
    env = GoopEnv(scenario, perturb=config.perturb)
    teacher = make_policies(env, {a: config.teacher for a in learners}, T_l=config.teacher_turn_length)
    rest = [a for a in env.possible_agents if a not in learners]
    alternatives = split_teams(config.others) or [""]
    others = [make_policies(env, parse_assignments(as_assignments(spec), rest)) if rest else {}
              for spec in alternatives]
    features = Features(env, config.n_slots)

    import torch

    torch.manual_seed(config.seed)
    low, high = np.asarray(env.model.control_low, float), np.asarray(env.model.control_high, float)
    network = build_network(features.dim, env.model.control_dim, hidden)
    optimizer = torch.optim.Adam(network.parameters(), lr=config.learning_rate)
    data: dict[str, Any] = {
        "scenario": config.scenario,
        "scenario_name": scenario.name,
        "scenario_spec": scenario.to_dict(),  # the game it learned (agents.distilled warns when it differs)
        "agent": config.agent,
        "agents": learners,
        "teacher": config.teacher,
        "teacher_options": {"T_l": config.teacher_turn_length},
        "others": config.others,
        "features": {"type": FEATURES, "n_slots": config.n_slots},
        "network": {"hidden": list(hidden), "activation": "tanh", "output": "unit action, tanh",
                    "obs_dim": features.dim, "act_dim": env.model.control_dim},
        "control_low": low.tolist(),
        "control_high": high.tolist(),
        "seed": config.seed,
        "perturb": config.perturb,
        "bc_episodes": config.bc_episodes,
        "dagger_iterations": config.dagger_iterations,
        "dagger_episodes": config.dagger_episodes,
        "beta": config.beta,
        "epochs": config.epochs,
        "batch_size": config.batch_size,
        "learning_rate": config.learning_rate,
    }

    def student() -> dict[str, DistilledPolicy]:
        layers = layers_of(network.state_dict())
        return {a: DistilledPolicy(env, a, "(training)", layers, data) for a in learners}

    rng = np.random.default_rng(config.seed)
    X: list[np.ndarray] = []
    Y: list[np.ndarray] = []
    history: list[dict[str, Any]] = []
    next_seed = config.seed
    run.start()
    for r in range(rounds):
        episodes = config.bc_episodes if r == 0 else config.dagger_episodes
        driver = None if r == 0 else student()
        t0 = time.perf_counter()
        outcome = _collect(env, learners, teacher, driver, others, config.seed, features, low, high,
                           range(next_seed, next_seed + episodes), config.beta if r else 0.0, rng, X, Y,
                           progress=not config.quiet, label=f"round {r}")
        collection = time.perf_counter() - t0
        t0 = time.perf_counter()
        loss = _fit(network, optimizer, np.concatenate(X), np.concatenate(Y), config.epochs, config.batch_size,
                    config.seed + r)
        entry = {"round": r, "kind": "bc" if r == 0 else "dagger",
                 "driven_by": "teacher" if r == 0 else (f"network of round {r - 1}" +
                                                        (f", teacher with probability {config.beta}" if config.beta else "")),
                 "seeds": [next_seed, next_seed + episodes - 1], **outcome,
                 "samples_total": int(sum(len(x) for x in X)), "loss": loss,
                 "collection_time": collection, "fit_time": time.perf_counter() - t0}
        history.append(entry)
        next_seed += episodes
        if not config.quiet:
            _write(f"round {r} ({entry['kind']}): {outcome['samples']} samples ({entry['samples_total']} in all), "
                   f"episodes by {entry['driven_by']}: success rate {outcome['success_rate']:.2f}, collision rate "
                   f"{outcome['collision_rate']:.2f}, crash rate {outcome['crash_rate']:.2f}; loss {loss:.4f}")
        if checkpoints is not None:
            save_model(checkpoints / f"round_{r}.pt", network, run.recorded({**data, "history": list(history)}))
    if config.final_episodes:
        t0 = time.perf_counter()
        outcome = _collect(env, learners, None, student(), others, config.seed, features, low, high,
                           range(next_seed, next_seed + config.final_episodes), 0.0, rng, None, None,
                           progress=not config.quiet, label="final")
        history.append({"round": "final", "driven_by": f"network of round {rounds - 1}",
                        "seeds": [next_seed, next_seed + config.final_episodes - 1], **outcome,
                        "collection_time": time.perf_counter() - t0})
        if not config.quiet:
            _write(f"final network: success rate {outcome['success_rate']:.2f}, collision rate "
                   f"{outcome['collision_rate']:.2f}")
    data = run.recorded({**data, "history": history})
    save_model(output, network, data)
    return output, data


# -- helpers --------------------------------------------------------------------------------


class _Driver:
    """A learning agent's policy while collecting: at every step its features and (with a teacher)
    the teacher's action as a unit action are recorded; the student's action is executed (the
    teacher's with probability ``beta``, or always without a student)."""

    def __init__(self, agent: str, teacher: Any, student: Any, features: Any, low: np.ndarray, high: np.ndarray,
                 beta: float, rng: np.random.Generator, X: list, Y: list):
        self.agent, self.teacher, self.student, self.features = agent, teacher, student, features
        self.low, self.high, self.beta, self.rng = low, high, beta, rng
        self.X, self.Y = X, Y

    def reset(self, seed: int | None = None) -> None:
        for policy in (self.teacher, self.student):
            if policy is not None:
                policy.reset(seed)

    def act(self, observation: Any) -> Any:
        from goop_env.actions import to_unit_action

        action = None
        if self.teacher is not None:
            self.X.append(self.features(self.agent))
            action = self.teacher.act(observation)  # control units: the environment's actions are continuous
            self.Y.append(np.clip(to_unit_action(action, self.low, self.high), -1.0, 1.0))
        if self.student is not None and not (action is not None and self.beta > 0 and self.rng.random() < self.beta):
            action = self.student.act(observation)
        return action


def _collect(env: Any, learners: list[str], teacher: dict[str, Any] | None, student: dict[str, Any] | None,
             others: list[dict[str, Any]], first_seed: int, features: Any, low: np.ndarray, high: np.ndarray,
             seeds: range, beta: float,
             rng: np.random.Generator, X: list | None, Y: list | None, progress: bool, label: str) -> dict[str, Any]:
    """Play one episode per seed (the others of episode ``seed - first_seed`` of the run: its
    alternative, in turn); append the labelled samples (of every learning agent) to ``X``,
    ``Y``; return the episodes' outcome (:func:`goop.episodes.play`): ``episodes``, ``samples``,
    ``success_rate`` and ``goal_rate`` (over episodes and learning agents: their outcome
    ``success``; their goal line crossed), ``collision_rate`` (as ``goop evaluate`` counts it),
    ``crash_rate`` (a collision or a vehicle beyond the drivable area) and ``level_1``: per learning
    agent, its level-1 violation summed over an episode, mean over the episodes."""
    from goop.episodes import play

    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    drivers = {a: _Driver(a, None if teacher is None else teacher[a], None if student is None else student[a],
                          features, low, high, beta, rng, xs, ys) for a in learners}

    def team(seed: int) -> dict[str, Any]:
        alternative = others[(seed - first_seed) % len(others)]
        return {a: drivers.get(a) or alternative[a] for a in env.possible_agents}

    played = list(play(env, team, seeds, progress=label if progress else None))
    if X is not None and xs:
        X.append(np.asarray(xs, dtype=np.float32))
        Y.append(np.asarray(ys, dtype=np.float32))
    n = max(len(played), 1)
    return {"episodes": len(played), "samples": len(xs),
            "success_rate": sum(e.outcome[a] == "success" for e in played for a in learners) / (n * len(learners)),
            "goal_rate": sum(bool(e.record.goal_reached[a]) for e in played for a in learners) / (n * len(learners)),
            "collision_rate": sum(e.collision for e in played) / n, "crash_rate": sum(e.crashed for e in played) / n,
            "level_1": {a: sum(float(e.violations[a][0]) for e in played) / n for a in learners}}


def _fit(network: Any, optimizer: Any, X: np.ndarray, Y: np.ndarray, epochs: int, batch_size: int, seed: int) -> float:
    """``epochs`` passes of minibatch Adam on the mean squared error; the last pass's mean loss."""
    import torch

    inputs, targets = torch.as_tensor(X), torch.as_tensor(Y)
    generator = torch.Generator().manual_seed(seed)
    loss_fn = torch.nn.MSELoss()
    mean = float("nan")
    network.train()
    for _ in range(epochs):
        order = torch.randperm(len(inputs), generator=generator)
        total = 0.0
        for i in range(0, len(order), batch_size):
            batch = order[i:i + batch_size]
            optimizer.zero_grad()
            loss = loss_fn(network(inputs[batch]), targets[batch])
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(batch)
        mean = total / len(order)
    network.eval()
    return mean


def _learners(text: str, agents: list[str]) -> list[str]:
    """The learning agents named by ``--agent`` (comma-separated), in scenario order."""
    names = [a.strip() for a in str(text).split(",") if a.strip()]
    unknown = [a for a in names if a not in agents]
    if not names or unknown:
        raise ValueError(f"unknown --agent {text!r}; expected one or more of {agents}, separated by commas")
    return [a for a in agents if a in names]


def _validate(config: DistillConfig) -> tuple[int, ...]:
    """Check every option (``ValueError`` naming the flag and the value); the hidden sizes."""
    check_integers(config, ("bc_episodes", "epochs", "batch_size", "threads", "n_slots", "teacher_turn_length"))
    check_integers(config, ("dagger_iterations", "final_episodes"), minimum=0)
    check_seed(config.seed)
    check_integers(config, ("dagger_episodes",), minimum=1 if config.dagger_iterations else 0)
    if not (isinstance(config.beta, (int, float)) and 0.0 <= config.beta <= 1.0):
        raise ValueError(f"--beta must be a probability in [0, 1], got {config.beta!r}")
    if not (isinstance(config.learning_rate, (int, float)) and math.isfinite(config.learning_rate)
            and config.learning_rate > 0):
        raise ValueError(f"--learning-rate must be a finite number > 0, got {config.learning_rate!r}")
    hidden = parse_hidden(config.hidden)
    total = config.bc_episodes + config.dagger_iterations * config.dagger_episodes + config.final_episodes
    check_seeds(config.seed, total, "episodes")
    return hidden


def _write(line: str) -> None:
    from tqdm import tqdm

    tqdm.write(line)

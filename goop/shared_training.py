"""Training several agents with one shared policy (parameter sharing) with Stable-Baselines3's PPO
while the other agents follow fixed policies, e.g. a planner per game (``goop train-shared``).

    goop train-shared --scenario highway --agents car_0,car_1 --others ambulance=lexibr \\
        --pretrain-others ambulance=distilled:models/ambulance_distilled.pt --pretrain-timesteps 1000000 \\
        --timesteps 2000000 --output models/cars_ppo.zip --seed 0

The learners are entries of one vector env (:class:`goop_env.vector.GoopSharedVecEnv`: ``--n-envs``
games, each learner of each game one entry, one policy acting for all of them), each observing from
its own point of view (``--observation``, default ``kinematics``: the ego frame of its lane, so the
car driving -x sees the road as the one driving +x does), acting in unit actions and rewarded with
its own environment reward (no shaping: the preference's lexicographic reward and the crash
penalty). The other agents run per game (:class:`goop_env.vector.per_env`: any policy name,
``lexibr`` included). Randomised starts are on (a Monte Carlo variation at every reset). A
curriculum is optional: ``--pretrain-timesteps`` steps against ``--pretrain-others`` (e.g. the
cheap distilled planner ambulance, 0.07 ms per decision), then ``--timesteps`` against
``--others``, the same model and observation/reward statistics going on. Training seeds stay
below :data:`goop.evaluation.HELD_OUT_SEED`. Observations and rewards are normalised with
``VecNormalize``; PPO's hyperparameters are SB3's defaults except ``n_steps`` (per entry),
``batch_size`` and ``n_epochs`` (flags).

Written (refusing to overwrite without ``--overwrite``; nothing is written on bad options):

- ``--output`` (``.zip``): the final model (SB3 format), policy ``sb3:PATH`` for every learner
  (``goop evaluate --teams standard --cars-model PATH``);
- its ``.json`` beside: scenario (``scenario_spec``), agents, others, curriculum, timesteps, seed,
  observation type, hyperparameters, spaces, control bounds, the observation normalisation
  statistics (:mod:`agents.learned` applies them), the per-rollout history of the training
  episodes that ended in it (their number, the mean return over learners and episodes, the crash
  rate = episodes ended before the game length), wall times, goop version and command line,
  and ``final_evaluation``: the saved model on ``--final-episodes`` held-out variations (seeds
  ``HELD_OUT_SEED ..``, the same as ``goop evaluate --perturb``'s), its collision rate, the
  ambulance's goal rate and each learner's mean violation per level.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from goop.configs import flag, replay_command
from goop.runs import Run, check_choice, check_integers, check_seed, threads_flag
from goop.scenarios import resolve_scenario
from goop.training import PPO_DEFAULTS
from goop_env.files import atomic_output, check_suffix

__all__ = ["SharedTrainConfig", "FLAGS", "train_shared", "command_line", "final_evaluation"]


@dataclass
class SharedTrainConfig:
    """What ``goop train-shared`` trains: every field with metadata is a flag ``--field-name``."""

    scenario: str = flag("highway", "built-in scenario name or TOML file")
    agents: str = flag("car_0,car_1", "the learning agents, comma-separated: one policy shared by all of them")
    others: str = flag("ambulance=lexibr", "policies of the other agents: one policy for all or AGENT=POLICY,...")
    timesteps: int = flag(1_000_000, "entry steps (summed over games and learners) against --others", int)
    pretrain_others: str | None = flag(None, "curriculum: the other agents' policies of a first phase "
                                        "(e.g. ambulance=distilled:models/ambulance_distilled.pt)")
    pretrain_timesteps: int = flag(0, "entry steps of the first phase against --pretrain-others (0: none)", int)
    output: str = flag("models/cars_ppo.zip", "the model file (.zip); its config goes beside it (.json)")
    checkpoint_folder: str | None = flag(None, "also write the model after the first phase of a curriculum there "
                                          "(pretrain.zip and .json)")
    seed: int = flag(0, "seed of the model and the games (below goop.evaluation.HELD_OUT_SEED)", int)
    n_envs: int = flag(16, "games in the vector env (each gives one entry per learner)", int)
    observation: str = flag("kinematics", "observation type (goop_env.observations), each learner its own view")
    n_steps: int = flag(256, "PPO rollout length per entry", int)
    batch_size: int = flag(256, "PPO minibatch size", int)
    n_epochs: int = flag(10, "PPO epochs per rollout", int)
    final_episodes: int = flag(50, "held-out variations the saved model plays at the end (seeds "
                               "goop.evaluation.HELD_OUT_SEED..; 0: none)", int)
    threads: int = threads_flag()
    overwrite: bool = flag(False, "replace an existing model (and its .json)", replay=False)
    quiet: bool = flag(False, "no progress lines", replay=False)
    hyperparameters: dict[str, Any] = field(default_factory=dict)


FLAGS = [f for f in fields(SharedTrainConfig) if f.metadata]


def command_line(config: SharedTrainConfig) -> str:
    """The ``goop train-shared`` command that reproduces ``config``."""
    return replay_command("goop train-shared", config, FLAGS)


def train_shared(config: SharedTrainConfig) -> tuple[Path, dict[str, Any]]:
    """Train as ``config`` says; return the saved model's path and its config dict."""
    from agents.base import as_assignments, make_policies, parse_assignments
    from agents.learned import config_path
    from goop_env.observations import OBSERVATION_TYPES
    from goop_env.vector import GoopSharedVecEnv, per_env, sb3_shared_vec_env

    check_integers(config, ("timesteps", "n_envs", "n_steps", "batch_size", "n_epochs", "threads"))
    check_integers(config, ("pretrain_timesteps", "final_episodes"), minimum=0)
    if (config.pretrain_timesteps > 0) != bool(config.pretrain_others):
        raise ValueError("--pretrain-timesteps and --pretrain-others go together, got "
                         f"{config.pretrain_timesteps!r} and {config.pretrain_others!r}")
    check_seed(config.seed)
    check_choice("observation", config.observation, OBSERVATION_TYPES)
    check_suffix(config.output, "--output", (".zip",))
    scenario = resolve_scenario(config.scenario)
    learners = [a.strip() for a in str(config.agents).split(",") if a.strip()]

    def others(text: str) -> per_env:
        rest = [a for a in scenario.agents if a not in learners]
        return per_env(lambda game: make_policies(game, parse_assignments(as_assignments(text), rest)))

    # bad agents, policies or observation types fail here, before anything is written
    phases = [(config.pretrain_others, config.pretrain_timesteps)] if config.pretrain_timesteps else []
    phases.append((config.others, config.timesteps))
    for text, _ in phases:
        probe = GoopSharedVecEnv(scenario, learners, others(text), 1, observation=config.observation)
        probe.reset(seed=config.seed)
        probe.step(probe.action_space.sample() * 0.0)
    model_path = Path(config.output)
    run = Run(command_line(config), [model_path, config_path(model_path)], overwrite=config.overwrite,
              threads=config.threads, what="a trained model", instead="--output")

    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    hyper = {"n_steps": config.n_steps, "batch_size": config.batch_size, "n_epochs": config.n_epochs,
             **PPO_DEFAULTS, **config.hyperparameters}
    T_g = scenario.T_g
    history: list[dict[str, Any]] = []

    class Record(BaseCallback):
        """Per rollout: the training episodes that ended (mean return, crash rate)."""

        def _on_training_start(self) -> None:
            self.returns: list[float] = []
            self.lengths: list[int] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.returns.append(info["episode"]["r"])
                    self.lengths.append(info["episode"]["l"])
            return True

        def _on_rollout_end(self) -> None:
            if not self.lengths:
                return
            entry = {"timesteps": int(self.num_timesteps), "phase": phase, "episodes": len(self.lengths),
                     "mean_return": sum(self.returns) / len(self.returns),
                     "crash_rate": sum(length < T_g for length in self.lengths) / len(self.lengths),
                     "wall_time": run.elapsed()}
            history.append(entry)
            if not config.quiet:
                print(f"[{phase}] {entry['timesteps']} steps, {entry['wall_time']:.0f} s: mean return "
                      f"{entry['mean_return']:.2f}, crash rate {entry['crash_rate']:.3f} ({entry['episodes']} episodes)",
                      flush=True)
            self.returns, self.lengths = [], []

    def record() -> dict[str, Any]:
        return {
            "scenario": config.scenario,
            "scenario_name": scenario.name,
            "scenario_spec": scenario.to_dict(),  # the game it learned (agents.learned warns when it differs)
            "agents": learners,
            "algo": "ppo",
            "parameter_sharing": True,
            "others": config.others,
            "pretrain_others": config.pretrain_others,
            "pretrain_timesteps": config.pretrain_timesteps,
            "timesteps": config.timesteps,
            "seed": config.seed,
            "perturb": True,
            "n_envs": config.n_envs,
            "observation": config.observation,
            "action": "unit",
            "reward": "environment (no shaping)",
            "hyperparameters": hyper,
            "history": list(history),
            "phase_wall_times": list(walls),
        }

    model = venv = raw = None
    walls: list[float] = []
    run.start()
    for i, (text, steps) in enumerate(phases):
        phase = "pretrain" if len(phases) == 2 and i == 0 else "train"
        raw = sb3_shared_vec_env(scenario, learners, others(text), config.n_envs, observation=config.observation)
        raw.seed(config.seed + 1000 * i)
        normalized = VecNormalize(raw, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=hyper["gamma"])
        if venv is not None:  # the curriculum goes on: the statistics the policy learned with
            normalized.obs_rms, normalized.ret_rms = venv.obs_rms, venv.ret_rms
            venv.close()
        venv = normalized
        if model is None:
            model = PPO("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, **hyper)
        else:
            model.set_env(venv)
        phase_start = time.perf_counter()
        model.learn(total_timesteps=steps, callback=Record(), reset_num_timesteps=False)
        walls.append(time.perf_counter() - phase_start)
        if i < len(phases) - 1 and config.checkpoint_folder:
            _save(run, Path(config.checkpoint_folder) / "pretrain.zip", model, venv, raw, record(), sum(walls))
    data = _save(run, model_path, model, venv, raw, record(), sum(walls))
    venv.close()
    if config.final_episodes:
        data["final_evaluation"] = final_evaluation(model_path, scenario, learners, config.others,
                                                    config.final_episodes)
        data = run.write_config(model_path, data, train_wall_time=sum(walls))
        if not config.quiet:
            e = data["final_evaluation"]
            print(f"final (held-out, {e['episodes']} episodes, seeds {e['seeds']}): collision rate "
                  f"{e['collision_rate']:.2f}, mean violations " + "; ".join(
                      f"{a} {' / '.join(f'{v:.3g}' for v in e['violations'][a])}" for a in learners), flush=True)
    return model_path, data


def final_evaluation(model_path: Path, scenario: Any, learners: list[str], others: str, episodes: int
                     ) -> dict[str, Any]:
    """The saved model driving every learner (``sb3:PATH``) with the other agents on ``others``,
    on ``episodes`` held-out variations (seeds ``HELD_OUT_SEED ..``, :func:`goop.episodes.play`, as
    ``goop evaluate`` plays them): the crash and collision rates, each learner's success rate, the
    ambulance's goal rate (if any) and each learner's mean violation per preference level, highest
    first."""
    from agents.base import as_assignments, make_policies, parse_assignments
    from goop.episodes import play
    from goop.evaluation import HELD_OUT_SEED
    from goop_env.env import GoopEnv

    rest = [a for a in scenario.agents if a not in learners]
    assignments = {a: f"sb3:{model_path}" for a in learners}
    assignments.update(parse_assignments(as_assignments(others), rest))
    assignments = {a: assignments[a] for a in scenario.agents}
    env = GoopEnv(scenario, perturb=True)
    played = list(play(env, make_policies(env, assignments), range(HELD_OUT_SEED, HELD_OUT_SEED + episodes),
                       perturb=True, names=assignments))
    n = max(len(played), 1)
    out = {"episodes": episodes, "seeds": f"{HELD_OUT_SEED}..{HELD_OUT_SEED + episodes - 1}", "perturb": True,
           "policies": ",".join(f"{a}={p}" for a, p in assignments.items()),
           "crash_rate": sum(e.crashed for e in played) / n, "collision_rate": sum(e.collision for e in played) / n,
           "success_rate": {a: sum(e.outcome[a] == "success" for e in played) / n for a in learners},
           "violations": {a: [sum(e.violations[a][k] for e in played) / n
                              for k in range(len(scenario.player(a).preference.names))] for a in learners}}
    ambulance = next((p.name for p in scenario.players if p.role == "ambulance"), None)
    if ambulance is not None:
        out["ambulance_goal_rate"] = sum(bool(e.record.goal_reached[ambulance]) for e in played) / n
    return out


def _save(run: Run, path: Path, model: Any, venv: Any, raw: Any, data: dict[str, Any], wall_time: float
          ) -> dict[str, Any]:
    """``model`` at ``path`` and its config beside it (:meth:`goop.runs.Run.write_config`, the
    training wall time ``wall_time`` [s]): ``data`` with ``venv``'s spaces and observation
    statistics and ``raw``'s control bounds, each file atomically; returns the config."""
    with atomic_output(path) as tmp:
        model.save(str(tmp))
    obs_rms = venv.obs_rms
    data = {**data, "trained_timesteps": int(model.num_timesteps),
            "observation_space": {"shape": list(venv.observation_space.shape), "dtype": str(venv.observation_space.dtype)},
            "action_space": {"shape": list(venv.action_space.shape), "low": -1.0, "high": 1.0,
                             "dtype": str(venv.action_space.dtype)},
            "control_low": raw.learner.low.tolist(), "control_high": raw.learner.high.tolist(),
            "obs_normalization": {"mean": obs_rms.mean.tolist(), "var": obs_rms.var.tolist(),
                                  "clip": float(venv.clip_obs), "epsilon": float(venv.epsilon)}}
    return run.write_config(path, data, train_wall_time=wall_time)

"""Training one agent with Stable-Baselines3 while the others follow fixed policies (``goop train``).

    goop train --scenario highway --agent ambulance --algo ppo --others scripted:yield \\
        --timesteps 200000 --output-folder models/ --seed 0 --perturb

The learner plays :class:`~goop_env.wrappers.SingleAgentEnv`'s game (unit actions, the environment's
reward) in ``--n-envs`` copies, batched in one process by default (``--vec batched``:
:mod:`goop_env.vector`, the other agents' scripted drivers batched too, other policies per game),
or as SB3's ``DummyVecEnv``/``SubprocVecEnv`` of single envs (``--vec dummy|subproc``); observations and rewards are normalised with ``VecNormalize``. An
``EvalCallback`` runs ``--eval-episodes`` deterministic episodes every ``--eval-freq`` steps on a
separate environment. Written into ``--output-folder``:

- ``<agent>_<algo>.zip``: the final model (SB3 format);
- ``<agent>_<algo>.json``: its config: scenario, agent, algo, others, timesteps, seed, perturb,
  hyperparameters, observation and action spaces, the control bounds the unit actions map to,
  the observation normalisation statistics (``mean``, ``var``, ``clip``, ``epsilon``, which
  :mod:`agents.learned` applies when acting), the evaluation history (environment reward, no
  shaping; the last entry, ``"final": true``, evaluates the saved model), the training wall time,
  the goop version and the command line.
"""

from __future__ import annotations

import json
import shlex
import sys
import tempfile
import time
from dataclasses import dataclass, field, fields
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

from goop.scenarios import resolve_scenario
from goop_env.files import atomic_output, atomic_write_text

__all__ = ["TrainConfig", "FLAGS", "VECS", "train", "command_line"]

VECS = ("batched", "dummy", "subproc")


def _flag(default: Any, text: str, parse: Callable[[str], Any] = str, replay: bool = True) -> Any:
    """A :class:`TrainConfig` field that is also a ``goop train`` flag ``--field-name`` with help
    ``text``, its value read by ``parse`` (a bool field is a switch); ``replay``: part of
    :func:`command_line`."""
    return field(default=default, metadata={"help": text, "parse": parse, "replay": replay})


@dataclass
class TrainConfig:
    """What ``goop train`` trains: every field with metadata is a flag ``--field-name``."""

    scenario: str = _flag("highway", "built-in scenario name or TOML file")
    agent: str = _flag("ambulance", "the learning agent")
    algo: str = _flag("ppo", "ppo or sac")
    others: str = _flag("scripted:yield", "policies of the other agents: one policy for all (scripted:yield) "
                        "or AGENT=POLICY,...")
    timesteps: int = _flag(100_000, "learner steps in total", int)
    output_folder: str = _flag("models", "where <agent>_<algo>.zip and .json go")
    seed: int = _flag(0, "seed of the model and the environments", int)
    perturb: bool = _flag(False, "train on Monte Carlo variations of the initial states")
    n_envs: int | None = _flag(None, "parallel environments (None: 4 for ppo, 1 for sac)", int)
    vec: str = _flag("batched", "how the n_envs copies run: batched (goop_env.vector, one process, array "
                     "operations; the fastest measured, scripts/bench_learn.py), dummy (SB3 DummyVecEnv) or "
                     "subproc (SB3 SubprocVecEnv) of single envs")
    eval_freq: int = _flag(10_000, "evaluate every N learner steps (summed over the environments)", int)
    eval_episodes: int = _flag(5, "episodes per evaluation", int)
    progress_shaping: float = _flag(0.0, "potential-based progress shaping per metre towards the goal, "
                                    "training only (0: off, the environment's reward only)", float)
    shaping_gamma: float = _flag(1.0, "discount of the shaping potential (1: the pure progress term; the "
                                 "learner's gamma: policy-invariant; see goop_env.wrappers)", float)
    threads: int = _flag(1, "torch threads (the machine is shared)", int, replay=False)
    overwrite: bool = _flag(False, "replace an existing <agent>_<algo>.zip (and .json) in the output folder",
                            replay=False)
    quiet: bool = _flag(False, "no progress bar or evaluation lines", replay=False)
    hyperparameters: dict[str, Any] = field(default_factory=dict)


FLAGS = [f for f in fields(TrainConfig) if f.metadata]  # the fields that are goop train flags


def command_line(config: TrainConfig) -> str:
    """The ``goop train`` command that reproduces ``config``."""
    parts = ["goop", "train"]
    for f in FLAGS:
        value = getattr(config, f.name)
        if not f.metadata["replay"] or value is None or value is False:
            continue
        parts.append("--" + f.name.replace("_", "-"))
        if value is not True:
            parts.append(repr(value) if isinstance(value, float) else str(value))
    return shlex.join(parts)


def train(config: TrainConfig) -> tuple[Path, dict[str, Any]]:
    """Train as ``config`` says; return the saved model's path and its config dict."""
    from agents.base import others_from
    from agents.learned import ALGOS, config_path
    from goop_env.wrappers import SingleAgentEnv

    _validate(config, ALGOS)
    scenario = resolve_scenario(config.scenario)
    others = others_from(config.others, config.agent)
    probe = SingleAgentEnv(scenario, config.agent, others)  # bad agents or policies fail here, early
    folder = Path(config.output_folder)
    model_path = folder / f"{config.agent}_{config.algo}.zip"
    existing = [p for p in (model_path, config_path(model_path)) if p.exists()]
    if existing and not config.overwrite:
        raise ValueError(f"{str(existing[0])!r} exists (a trained model); pass --overwrite to replace it, "
                         "or choose another --output-folder")
    folder.mkdir(parents=True, exist_ok=True)

    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize, sync_envs_normalization
    import stable_baselines3

    torch.set_num_threads(config.threads)
    n_envs = config.n_envs or (4 if config.algo == "ppo" else 1)

    hyper = _hyper(config, n_envs)

    def make(shaping: float):
        def build():
            return Monitor(SingleAgentEnv(scenario, config.agent, others, perturb=config.perturb,
                                          progress_shaping=shaping, shaping_gamma=config.shaping_gamma))
        return build

    if config.vec == "batched":
        from agents.base import batched_others_from
        from goop_env.vector import sb3_vec_env

        venv = sb3_vec_env(scenario, config.agent, batched_others_from(config.others, config.agent), n_envs,
                           perturb=config.perturb, progress_shaping=config.progress_shaping,
                           shaping_gamma=config.shaping_gamma)
    elif config.vec == "subproc":
        from stable_baselines3.common.vec_env import SubprocVecEnv

        venv = SubprocVecEnv([make(config.progress_shaping) for _ in range(n_envs)])
    else:
        venv = DummyVecEnv([make(config.progress_shaping) for _ in range(n_envs)])
    venv.seed(config.seed)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=hyper.get("gamma", 0.99))
    eval_env = DummyVecEnv([make(0.0)])  # evaluated on the environment's reward
    eval_env.seed(config.seed + 10_000)
    eval_env = VecNormalize(eval_env, training=False, norm_obs=True, norm_reward=False, clip_obs=10.0)

    history: list[dict[str, float]] = []
    logdir = tempfile.TemporaryDirectory(prefix="goop-train-")

    class RecordEval(BaseCallback):
        def _on_step(self) -> bool:
            parent = self.parent
            entry = {"timesteps": int(self.num_timesteps), "mean_reward": float(parent.last_mean_reward),
                     "mean_length": float(_mean(parent.evaluations_length[-1]) if parent.evaluations_length else 0.0)}
            history.append(entry)
            if not config.quiet:
                _write(f"eval at {entry['timesteps']} steps: mean reward {entry['mean_reward']:.2f}")
            return True

    evaluation = EvalCallback(
        eval_env,
        n_eval_episodes=config.eval_episodes,
        eval_freq=max(config.eval_freq // n_envs, 1),
        deterministic=True,
        callback_after_eval=RecordEval(),
        log_path=str(Path(logdir.name)),  # evaluations.npz in a temporary folder (the history goes into the JSON)
        verbose=0,
    )
    callbacks: list[Any] = [evaluation]
    if not config.quiet:
        callbacks.append(_progress_bar(_trained_steps(config.timesteps, hyper.get("n_steps", 1) * n_envs)))
    cls = getattr(stable_baselines3, ALGOS[config.algo])
    model = cls("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, **hyper)
    start = time.perf_counter()
    model.learn(total_timesteps=config.timesteps, callback=CallbackList(callbacks))
    wall = time.perf_counter() - start
    with atomic_output(model_path) as tmp:
        model.save(str(tmp))
    # PPO may update once more after the last periodic evaluation: evaluate the saved model too
    sync_envs_normalization(venv, eval_env)
    rewards, lengths = evaluate_policy(model, eval_env, n_eval_episodes=config.eval_episodes, deterministic=True,
                                       return_episode_rewards=True)
    history.append({"timesteps": int(model.num_timesteps), "mean_reward": _mean(rewards),
                    "mean_length": _mean(lengths), "final": True})
    if not config.quiet:
        _write(f"final model: mean reward {history[-1]['mean_reward']:.2f}, mean length {history[-1]['mean_length']:.1f}")

    obs_rms = venv.obs_rms
    data = {
        "scenario": config.scenario,
        "scenario_name": scenario.name,
        "scenario_spec": scenario.to_dict(),  # the game it learned (agents.learned warns when it differs)
        "agent": config.agent,
        "algo": config.algo,
        "others": config.others,
        "timesteps": config.timesteps,
        "trained_timesteps": int(model.num_timesteps),
        "seed": config.seed,
        "perturb": config.perturb,
        "progress_shaping": config.progress_shaping,
        "shaping_gamma": config.shaping_gamma,
        "n_envs": n_envs,
        "vec": config.vec,
        "hyperparameters": hyper,
        "observation_space": {"shape": list(probe.observation_space.shape), "dtype": str(probe.observation_space.dtype)},
        "action_space": {"shape": list(probe.action_space.shape), "low": -1.0, "high": 1.0,
                         "dtype": str(probe.action_space.dtype)},
        "control_low": probe.low.tolist(),
        "control_high": probe.high.tolist(),
        "obs_normalization": {"mean": obs_rms.mean.tolist(), "var": obs_rms.var.tolist(),
                              "clip": float(venv.clip_obs), "epsilon": float(venv.epsilon)},
        "evaluations": history,
        "train_wall_time": wall,
        "goop_version": _version(),
        "command": command_line(config),
        "argv": list(sys.argv),
    }
    atomic_write_text(config_path(model_path), json.dumps(data, indent=2) + "\n")
    venv.close()
    eval_env.close()
    logdir.cleanup()
    return model_path, data


# -- helpers --------------------------------------------------------------------------------


def _validate(config: TrainConfig, algos: dict[str, str]) -> None:
    if config.algo not in algos:
        raise ValueError(f"--algo must be one of {sorted(algos)}, got {config.algo!r}")
    for name in ("timesteps", "eval_freq", "eval_episodes", "threads"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be a positive integer, got {value!r}")
    if not (config.progress_shaping >= 0.0 and config.progress_shaping < float("inf")):
        raise ValueError(f"--progress-shaping must be a finite number >= 0, got {config.progress_shaping!r}")
    if not (0.0 < config.shaping_gamma <= 1.0):
        raise ValueError(f"--shaping-gamma must be in (0, 1], got {config.shaping_gamma!r}")
    if config.vec not in VECS:
        raise ValueError(f"--vec must be one of {VECS}, got {config.vec!r}")
    if config.n_envs is not None and config.n_envs < 1:
        raise ValueError(f"--n-envs must be a positive integer, got {config.n_envs!r}")


def _hyper(config: TrainConfig, n_envs: int) -> dict[str, Any]:
    """The algorithm's hyperparameters (SB3 defaults except where an episode of ~80 steps calls
    for smaller rollouts), overridden by ``config.hyperparameters``."""
    if config.algo == "ppo":
        n_steps = max(64, min(512, config.timesteps // n_envs))
        base = {"n_steps": n_steps, "batch_size": 64, "n_epochs": 10, "gamma": 0.99, "gae_lambda": 0.95,
                "learning_rate": 3e-4, "ent_coef": 0.0, "clip_range": 0.2}
    else:
        base = {"learning_rate": 3e-4, "buffer_size": 200_000, "learning_starts": min(1000, config.timesteps // 2),
                "batch_size": 256, "gamma": 0.99, "tau": 0.005}
    return {**base, **config.hyperparameters}


def _trained_steps(timesteps: int, chunk: int) -> int:
    """The learner steps SB3 actually trains for ``timesteps``: it collects whole chunks of
    ``chunk`` steps (PPO: ``n_steps * n_envs`` per rollout; SAC: ``n_envs`` per step)."""
    return -(-timesteps // chunk) * chunk


def _progress_bar(total: int) -> Any:
    """A tqdm bar over the learner steps (SB3's own bar needs ``rich``, which is not installed)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class ProgressBar(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, desc="train", unit="step", dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(self.model.num_timesteps - self.bar.n)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return ProgressBar()


def _write(line: str) -> None:
    from tqdm import tqdm

    tqdm.write(line)


def _mean(values: Any) -> float:
    import numpy as np

    return float(np.mean(values))


def _version() -> str:
    try:
        return metadata.version("goop")
    except metadata.PackageNotFoundError:
        return "unknown"

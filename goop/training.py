"""Training one agent with Stable-Baselines3 while the others follow fixed policies (``goop train``).

    goop train --scenario highway --agent ambulance --algo ppo --others car_0=scripted:yield,car_1=scripted:lane \\
        --timesteps 2000000 --n-envs 64 --progress-shaping 0.05 --goal-bonus 20 --keep best \\
        --bc-expert scripted:overtake --output-folder out/

(the shipped PPO ambulance's recipe, ``models/README.md``; without ``--bc-expert`` PPO never
finds the pass, ``docs/learning.md``).

The learner plays :class:`~goop_env.wrappers.SingleAgentEnv`'s game in ``--n-envs`` copies,
batched in one process by default (``--vec batched``: :mod:`goop_env.vector`, the other agents'
scripted drivers batched too, other policies per game), or as SB3's
``DummyVecEnv``/``SubprocVecEnv`` of single envs (``--vec dummy|subproc``); observations and
rewards are normalised with ``VecNormalize``.

- **Starts**: every reset samples a Monte Carlo variation of the initial states (the default,
  ``--perturb``); ``--no-perturb`` trains on the paper's exact start. The training games are
  seeded with ``--seed + i`` (game ``i``), below :data:`goop.evaluation.HELD_OUT_SEED`.
- **Warm start**: ``--bc-expert scripted:BEHAVIOUR`` first clones a scripted driver of the
  learner into the fresh PPO policy (behaviour cloning on ``--bc-steps`` of its own driving, then
  ``--bc-rounds`` DAgger rounds; :mod:`goop.imitation`); the evaluation after it is the learning
  curve's first row (0 steps) and ``behaviour_cloning`` in the JSON says what was cloned.
- **Spaces**: ``--observation`` is the game's observation type (:mod:`goop_env.observations`,
  default ``kinematics``); ``--action`` the learner's action type: ``unit`` (``[-1, 1]``
  mapped to the control box; PPO and SAC) or ``discrete`` (the meta-actions of
  :class:`~goop_env.actions.DiscreteMetaAction`, executed by the learner's own controller while
  the other agents drive in control units, :class:`~goop_env.actions.OwnActions`; PPO and DQN).
- **Reward**: the environment's (lexicographic, unchanged), plus, for training only, the optional
  potential-based ``--progress-shaping`` and the optional ``--goal-bonus`` (paid once per episode
  when the goal is first reached) (:mod:`goop_env.wrappers`); evaluations never include them.
- **Evaluations**: every ``--eval-freq`` learner steps, ``--eval-episodes`` deterministic episodes
  on the held-out validation block (seeds :data:`VALIDATION_SEED` ``+ i``, with
  ``--perturb`` variations as in training); after training, the saved model on
  ``--final-episodes`` held-out variations, seeds ``HELD_OUT_SEED + i`` (the same episodes as
  ``goop evaluate --seed 10000 --perturb``); ``--keep best`` saves the checkpoint of the best
  validation evaluation instead of the last model (its ``selected_timesteps`` in the JSON). Each
  plays its episodes through :func:`goop.episodes.play` (as ``goop evaluate`` does) and reports
  the mean environment return, the learner's success rate and progress (its outcomes,
  :mod:`goop_env.outcomes`), the crash rate (any vehicle), the goal rate (its goal line crossed),
  the collision rate (any vehicle), the learner's off-road rate, the mean episode length and the
  closest approach to the goal line.
  ``--tensorboard DIR`` also logs SB3's training scalars and these (needs ``tensorboard``).

Written into ``--output-folder``:

- ``<agent>_<algo>.zip``: the final model (SB3 format);
- ``<agent>_<algo>.json``: its config: scenario (``scenario_spec``, the game it learned), agent,
  algo, others, timesteps, seed, perturb, observation and action types, shaping, hyperparameters,
  spaces, the control bounds the unit actions map to, the observation normalisation statistics
  (``mean``, ``var``, ``clip``, ``epsilon``, which :mod:`agents.learned` applies when acting), the
  evaluation history (the last entry, ``"final": true``, the held-out evaluation of the saved
  model), the training wall time, the goop version and the command line;
- ``<agent>_<algo>_curve.csv`` and ``_curve.png``: the learning curve, one row per evaluation
  (:data:`CURVE_FIELDS`: ``timesteps``, ``wall_time`` [s], ``mean_return``, ``success_rate``,
  ``crash_rate``, ``progress``, ``goal_rate``, ``collision_rate``, ``off_road_rate``,
  ``mean_length``, ``closest_to_goal`` [m], ``seeds``, ``final``), rewritten
  after every evaluation.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import tempfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from goop.configs import flag, replay_command
from goop.evaluation import HELD_OUT_SEED
from goop.results import ResultsCSV
from goop.runs import Run, check_choice, check_integers, check_seed, check_seeds, threads_flag
from goop.scenarios import resolve_scenario
from goop_env.files import atomic_output

__all__ = ["TrainConfig", "FLAGS", "VECS", "ACTIONS", "VALIDATION_SEED", "PPO_DEFAULTS", "train", "command_line",
           "curve_paths", "output_paths", "hyperparameters"]

VECS = ("batched", "dummy", "subproc")
ACTIONS = ("unit", "discrete")  # the learner's action types (goop_env.actions)
KEEPS = ("last", "best")
VALIDATION_SEED = HELD_OUT_SEED + 1000
"""First seed of the periodic evaluations during training: held out from training too, and a
different block from the final evaluation's seeds ``HELD_OUT_SEED ..`` (so that watching the curve
does not select on the published episodes)."""
PPO_DEFAULTS = {"gamma": 0.99, "gae_lambda": 0.95, "learning_rate": 3e-4, "ent_coef": 0.0, "clip_range": 0.2}
"""PPO's hyperparameters besides the rollout (``n_steps``, ``batch_size``, ``n_epochs``), for
``goop train`` and ``goop train-shared`` (SB3's defaults, entropy bonus 0)."""
CURVE_FIELDS = ["timesteps", "wall_time", "mean_return", "success_rate", "crash_rate", "progress", "goal_rate",
                "collision_rate", "off_road_rate", "mean_length", "closest_to_goal", "seeds", "final"]


@dataclass
class TrainConfig:
    """What ``goop train`` trains: every field with metadata is a flag ``--field-name``."""

    scenario: str = flag("highway", "built-in scenario name or TOML file")
    agent: str = flag("ambulance", "the learning agent")
    algo: str = flag("ppo", "ppo, sac or dqn")
    others: str = flag("scripted:yield", "policies of the other agents: one policy for all (scripted:yield) "
                        "or AGENT=POLICY,...")
    timesteps: int = flag(100_000, "learner steps in total", int)
    output_folder: str = flag("models", "where <agent>_<algo>.zip, .json and _curve.csv/.png go")
    seed: int = flag(0, "seed of the model and the training environments (game i: seed + i, below the "
                      f"held-out seeds {HELD_OUT_SEED}..)", int)
    perturb: bool = flag(True, "train on Monte Carlo variations of the initial states (--no-perturb: the "
                          "scenario's exact start)")
    observation: str = flag("kinematics", "observation type of the game (goop_env.observations: full, "
                             "kinematics, occupancy)")
    action: str | None = flag(None, "the learner's action type: unit ([-1, 1] to the control box) or discrete "
                               "(meta-actions; its own controller, the others drive in control units); "
                               "None: discrete for dqn, unit otherwise")
    n_envs: int | None = flag(None, "parallel environments (None: 128 for ppo, measured with "
                               "scripts/bench_learn.py --sweep; 8 for dqn; 1 for sac)", int)
    vec: str = flag("batched", "how the n_envs copies run: batched (goop_env.vector, one process, array "
                     "operations; the fastest measured, scripts/bench_learn.py), dummy (SB3 DummyVecEnv) or "
                     "subproc (SB3 SubprocVecEnv) of single envs")
    eval_freq: int = flag(250_000, "evaluate every N learner steps (summed over the environments)", int)
    eval_episodes: int = flag(50, f"episodes per periodic evaluation (validation seeds {VALIDATION_SEED}..)", int)
    final_episodes: int = flag(50, f"held-out episodes of the final evaluation (seeds {HELD_OUT_SEED}..)", int)
    progress_shaping: float = flag(0.0, "potential-based progress shaping per metre towards the goal, "
                                    "training only (0: off, the environment's reward only)", float)
    shaping_gamma: float = flag(1.0, "discount of the shaping potential (1: the pure progress term; the "
                                 "learner's gamma: policy-invariant; see goop_env.wrappers)", float)
    goal_bonus: float = flag(0.0, "reward added once per episode when the learner first reaches its goal, "
                              "training only (0: off; see goop_env.wrappers)", float)
    init: str | None = flag(None, "start from this goop train model (.zip, with its .json: its weights and "
                             "observation statistics) instead of a fresh one: fine-tuning, e.g. a curriculum "
                             "from an easier task; same algorithm, observation and action type")
    bc_expert: str | None = flag(None, "before PPO, clone this scripted driver of the learner (scripted:BEHAVIOUR, "
                                  "e.g. scripted:overtake) into the fresh policy: a warm start (goop.imitation; "
                                  "unit actions)")
    bc_steps: int = flag(200_000, "learner steps the --bc-expert drives in the training games", int)
    bc_rounds: int = flag(4, "DAgger rounds after the expert's: the policy drives --bc-steps more, the expert "
                           "labels them", int)
    bc_epochs: int = flag(10, "passes of behaviour cloning over the states so far, after every round", int)
    bc_std: float = flag(0.2, "the policy's standard deviation after cloning (PPO's exploration)", float)
    bc_partners: str | None = flag(None, "after training, DAgger of --bc-expert in single games among these other "
                                    "vehicles and the --others ones: policy assignments (car_0=lexibr,car_1=lexibr), "
                                    "teams separated by ';' (goop.imitation.dagger_among)")
    bc_partner_rounds: int = flag(4, "DAgger rounds among --bc-partners after the expert's own", int)
    bc_partner_episodes: int = flag(30, "episodes per team and round among --bc-partners", int)
    keep: str = flag("last", "which model to save: last (the end of training) or best (the periodic evaluation "
                      "with the highest goal rate minus collision rate, ties to the higher return; on the validation "
                      "seeds, never the held-out ones)")
    tensorboard: str | None = flag(None, "also log to this TensorBoard folder (needs the tensorboard package)",
                                    replay=False)
    threads: int = threads_flag()
    overwrite: bool = flag(False, "replace an existing <agent>_<algo>.zip (and .json, _curve.*) in the output "
                            "folder", replay=False)
    quiet: bool = flag(False, "no progress bar or evaluation lines", replay=False)
    hyperparameters: dict[str, Any] = field(default_factory=dict)


FLAGS = [f for f in fields(TrainConfig) if f.metadata]  # the fields that are goop train flags


def command_line(config: TrainConfig) -> str:
    """The ``goop train`` command that reproduces ``config``."""
    return replay_command("goop train", config, FLAGS)


def curve_paths(model_path: str | Path) -> tuple[Path, Path]:
    """The learning curve's CSV and PNG beside a model: ``models/ambulance_ppo.zip`` ->
    ``models/ambulance_ppo_curve.csv``, ``models/ambulance_ppo_curve.png``."""
    path = Path(model_path)
    stem = path.with_suffix("") if path.suffix == ".zip" else path
    return stem.with_name(stem.name + "_curve.csv"), stem.with_name(stem.name + "_curve.png")


def output_paths(model_path: str | Path) -> list[Path]:
    """What ``goop train`` writes for the model ``model_path``: the model, its ``.json`` and its
    learning curve (:func:`curve_paths`)."""
    from agents.learned import config_path

    return [Path(model_path), config_path(model_path), *curve_paths(model_path)]


def train(config: TrainConfig) -> tuple[Path, dict[str, Any]]:
    """Train as ``config`` says; return the saved model's path and its config dict."""
    from agents.base import batched_others_from, others_from
    from agents.learned import ALGOS
    from goop_env.wrappers import SingleAgentEnv

    _validate(config, ALGOS)
    scenario = resolve_scenario(config.scenario)
    action = _learner_action(config)
    others = others_from(config.others, config.agent)
    learner_action = None if action == "unit" else action
    # bad agents, policies or observation types fail here, early
    probe = SingleAgentEnv(scenario, config.agent, others, observation=config.observation, learner_action=learner_action)
    model_path = Path(config.output_folder) / f"{config.agent}_{config.algo}.zip"
    curve_csv, curve_png = curve_paths(model_path)
    run = Run(command_line(config), output_paths(model_path), overwrite=config.overwrite, threads=config.threads,
              what="a trained model", instead="--output-folder")
    n_envs = _n_envs(config)

    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    import stable_baselines3

    hyper = hyperparameters(config, n_envs)
    view = dict(perturb=config.perturb, observation=config.observation, learner_action=learner_action,
                progress_shaping=config.progress_shaping, shaping_gamma=config.shaping_gamma, goal_bonus=config.goal_bonus)

    def make():
        return Monitor(SingleAgentEnv(scenario, config.agent, others, **view))

    if config.vec == "batched":
        from goop_env.vector import sb3_vec_env

        venv = sb3_vec_env(scenario, config.agent, batched_others_from(config.others, config.agent), n_envs, **view)
    elif config.vec == "subproc":
        from stable_baselines3.common.vec_env import SubprocVecEnv

        venv = SubprocVecEnv([make for _ in range(n_envs)])
    else:
        venv = DummyVecEnv([make for _ in range(n_envs)])
    venv.seed(config.seed)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=hyper.get("gamma", 0.99))

    def evaluate(seed: int, episodes: int) -> dict[str, Any]:
        return evaluate_learner(model, _policy_config(), scenario, config.agent, config.others, seed, episodes,
                                perturb=config.perturb)

    def _policy_config() -> dict[str, Any]:
        """What the saved model's JSON will say of how it acts (its current normalisation)."""
        return {"algo": config.algo, "observation": config.observation, "scenario_spec": scenario.to_dict(),
                "control_low": probe.low.tolist(), "control_high": probe.high.tolist(),
                "obs_normalization": _normalization(venv)}

    history: list[dict[str, Any]] = []
    run.start()

    def record(entry: dict[str, Any]) -> None:
        history.append({**entry, "wall_time": run.elapsed()})
        ResultsCSV(curve_csv, CURVE_FIELDS, lambda row: row["timesteps"]).rewrite(_curve_rows(history))
        if not config.quiet:
            e = history[-1]
            _write(f"{'final (held-out)' if e.get('final') else 'eval'} at {e['timesteps']} steps: return "
                   f"{e['mean_return']:.2f}, success {e['success_rate']:.2f}, progress {e['progress']:.2f}, "
                   f"collision {e['collision_rate']:.2f}, "
                   f"off road {e['off_road_rate']:.2f}, closest to goal {e['closest_to_goal']:.1f} m ({e['episodes']} episodes, "
                   f"seeds {e['seeds']})")

    checkpoints = tempfile.TemporaryDirectory(prefix="goop-train-")
    best: dict[str, Any] = {}

    def validate(timesteps: int) -> None:
        entry = {"timesteps": timesteps, **evaluate(VALIDATION_SEED, config.eval_episodes)}
        record(entry)
        if config.keep == "best" and (not best or _merit(entry) > _merit(best["entry"])):
            path = Path(checkpoints.name) / f"best-{timesteps}.zip"
            model.save(str(path))
            best.update(entry=entry, path=path, obs_rms=copy.deepcopy(venv.obs_rms))

    class PeriodicEval(BaseCallback):
        def _on_training_start(self) -> None:
            self.next_eval = config.eval_freq

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.next_eval += config.eval_freq
                validate(int(self.num_timesteps))
                for key in ("mean_return", "success_rate", "crash_rate", "progress", "goal_rate", "collision_rate"):
                    self.logger.record(f"eval/{key}", history[-1][key])
            return True

    callbacks: list[Any] = [PeriodicEval()]
    if not config.quiet:
        chunk = hyper.get("n_steps", 1) * n_envs if config.algo == "ppo" else n_envs
        callbacks.append(_progress_bar(_trained_steps(config.timesteps, chunk)))
    cls = getattr(stable_baselines3, ALGOS[config.algo])
    if config.init is None:
        model = cls("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, tensorboard_log=config.tensorboard,
                    **hyper)
    else:
        model = _fine_tuned(cls, config, venv, hyper)
    cloned = None
    if config.bc_expert is not None:
        from goop.imitation import clone_expert

        cloned = clone_expert(model, venv, config.agent, config.bc_expert, config.bc_steps, config.bc_epochs,
                              config.bc_std, rounds=config.bc_rounds)
        if not config.quiet:
            _write(f"cloned {cloned.expert} from {cloned.samples} samples, {cloned.rounds} DAgger rounds (expert success "
                   f"{cloned.expert_success:.2f} over {cloned.episodes} episodes): action loss {cloned.action_loss:.4f}, value loss "
                   f"{cloned.value_loss:.4f}, {cloned.wall_time:.0f} s")
        validate(0)
    model.learn(total_timesteps=config.timesteps, callback=CallbackList(callbacks),
                tb_log_name=f"{config.agent}_{config.algo}")
    wall = run.elapsed()
    selected = trained = int(model.num_timesteps)
    if config.keep == "best":
        if history[-1]["timesteps"] != model.num_timesteps:  # (PPO may update once more after the last one)
            validate(int(model.num_timesteps))
        if best["entry"]["timesteps"] != model.num_timesteps:
            selected = int(best["entry"]["timesteps"])
            model = cls.load(str(best["path"]), env=venv, device="cpu")
            venv.obs_rms = best["obs_rms"]  # the observation statistics it acted with
    partners = None
    if config.bc_partners is not None:
        from goop.imitation import dagger_among

        teams = _partner_teams(config)
        partners = dagger_among(model, _policy_config(), scenario, config.agent, config.bc_expert, teams,
                                config.bc_partner_rounds, config.bc_partner_episodes, _partner_seed(config),
                                config.bc_epochs)
        if not config.quiet:
            rates = "; ".join(f"{t}: success {r['success_rate']:.2f}, crash {r['crash_rate']:.2f}"
                              for t, r in partners.last_round.items())
            _write(f"DAgger among {len(teams)} teams ({partners.samples} samples, {partners.wall_time:.0f} s): "
                   f"action loss {partners.action_loss:.4f}; last round {rates}")
    if config.overwrite:
        curve_png.unlink(missing_ok=True)
    with atomic_output(model_path) as tmp:
        model.save(str(tmp))
    # the saved model on the held-out seeds
    record({"timesteps": int(model.num_timesteps), **evaluate(HELD_OUT_SEED, config.final_episodes), "final": True,
            "selected_timesteps": selected})
    save_learning_curve(history, curve_png, title=f"{config.agent} {config.algo} on {scenario.name}")
    checkpoints.cleanup()

    space = probe.action_space
    data = {
        "scenario": config.scenario,
        "scenario_name": scenario.name,
        "scenario_spec": scenario.to_dict(),  # the game it learned (agents.learned warns when it differs)
        "agent": config.agent,
        "algo": config.algo,
        "others": config.others,
        "timesteps": config.timesteps,
        "trained_timesteps": trained,
        "seed": config.seed,
        "perturb": config.perturb,
        "observation": config.observation,
        "action": action,
        "progress_shaping": config.progress_shaping,
        "shaping_gamma": config.shaping_gamma,
        "goal_bonus": config.goal_bonus,
        "n_envs": n_envs,
        "vec": config.vec,
        "hyperparameters": hyper,
        "observation_space": {"shape": list(probe.observation_space.shape), "dtype": str(probe.observation_space.dtype)},
        "action_space": ({"n": int(space.n), "dtype": str(space.dtype)} if hasattr(space, "n") else
                         {"shape": list(space.shape), "low": -1.0, "high": 1.0, "dtype": str(space.dtype)}),
        "control_low": probe.low.tolist(),
        "control_high": probe.high.tolist(),
        "obs_normalization": _normalization(venv),
        "init": config.init,
        "behaviour_cloning": None if cloned is None else {**asdict(cloned), "steps": config.bc_steps,
                                                          "epochs": config.bc_epochs},
        "dagger_among_partners": None if partners is None else asdict(partners),
        "keep": config.keep,
        "selected_timesteps": selected,
        "evaluations": history,
        "validation_seed": VALIDATION_SEED,
        "held_out_seed": HELD_OUT_SEED,
    }
    data = run.write_config(model_path, data, train_wall_time=wall)
    venv.close()
    return model_path, data


def evaluate_learner(model: Any, policy_config: Mapping[str, Any], scenario: Any, agent: str, others: str, seed: int,
                     episodes: int, *, perturb: bool = True) -> dict[str, Any]:
    """``episodes`` deterministic episodes of ``model`` as ``agent`` (an
    :class:`agents.learned.SB3Policy` with ``policy_config``: what the saved model's JSON holds,
    its observation type, normalisation and control bounds), the others on policies ``others``,
    episode ``i`` seeded ``seed + i`` (the variation ``goop evaluate --seed SEED`` plays as its
    episode ``i``), through :func:`goop.episodes.play`: the learner's mean environment return (no
    shaping), success rate, mean progress, the crash rate (a collision or a centre beyond the hard
    limit, any vehicle), the collision rate (any vehicle), the off-road rate (the learner's centre
    left the drivable area), the goal rate (its goal line crossed), the mean length and its closest
    distance to its goal line [m] (mean over the episodes)."""
    from agents.base import as_assignments, make_policies, parse_assignments
    from agents.learned import SB3Policy
    from goop.episodes import play
    from goop_env.env import GoopEnv

    env = GoopEnv(scenario, perturb=perturb, observation=policy_config.get("observation"))
    rest = [a for a in env.possible_agents if a != agent]
    policies = {**make_policies(env, parse_assignments(as_assignments(others), rest)),
                agent: SB3Policy(env, agent, "(training)", model, dict(policy_config))}
    played = list(play(env, policies, range(seed, seed + episodes), perturb=perturb))
    n = max(len(played), 1)
    return {"episodes": int(episodes), "seeds": f"{seed}-{seed + episodes - 1}",
            "mean_return": sum(e.return_[agent] for e in played) / n,
            "success_rate": sum(e.outcome[agent] == "success" for e in played) / n,
            "progress": sum(e.progress[agent] for e in played) / n,
            "crash_rate": sum(e.crashed for e in played) / n,
            "goal_rate": sum(bool(e.record.goal_reached[agent]) for e in played) / n,
            "collision_rate": sum(e.collision for e in played) / n,
            "off_road_rate": sum(e.outcome[agent] == "off_road" for e in played) / n,
            "mean_length": sum(e.steps for e in played) / n,
            "closest_to_goal": sum(e.closest[agent] for e in played) / n}


def save_learning_curve(history: list[dict[str, Any]], path: Path, title: str = "") -> Path:
    """The learning curve (:func:`goop.figures.learning_curve_figure`) saved to ``path``."""
    from goop.figures import learning_curve_figure, save_figure

    return save_figure(learning_curve_figure(history, title), path)


# -- helpers --------------------------------------------------------------------------------


_DEFAULT_N_ENVS = {"ppo": 128, "sac": 1, "dqn": 8}  # PPO: scripts/bench_learn.py --sweep (models/README.md)


def _validate(config: TrainConfig, algos: dict[str, str]) -> None:
    """Check every option (``ValueError`` naming the flag and the value) before anything is built."""
    from goop_env.observations import OBSERVATION_TYPES

    check_choice("algo", config.algo, algos)
    check_integers(config, ("timesteps", "eval_freq", "eval_episodes", "final_episodes", "threads"))
    if config.final_episodes > VALIDATION_SEED - HELD_OUT_SEED:
        raise ValueError(f"--final-episodes must be at most {VALIDATION_SEED - HELD_OUT_SEED} (seeds {HELD_OUT_SEED}.. "
                         f"stay below the validation seeds {VALIDATION_SEED}..), got {config.final_episodes!r}")
    check_seed(config.seed)
    if not (config.progress_shaping >= 0.0 and config.progress_shaping < float("inf")):
        raise ValueError(f"--progress-shaping must be a finite number >= 0, got {config.progress_shaping!r}")
    if not (0.0 < config.shaping_gamma <= 1.0):
        raise ValueError(f"--shaping-gamma must be in (0, 1], got {config.shaping_gamma!r}")
    if not (config.goal_bonus >= 0.0 and config.goal_bonus < float("inf")):
        raise ValueError(f"--goal-bonus must be a finite number >= 0, got {config.goal_bonus!r}")
    if config.init is not None:
        _init_config(config)
    check_choice("vec", config.vec, VECS)
    if config.n_envs is not None:
        check_integers(config, ("n_envs",))
    check_seeds(config.seed, _n_envs(config), "environments")
    check_choice("observation", config.observation, OBSERVATION_TYPES)
    check_choice("keep", config.keep, KEEPS)
    if config.action is not None:
        check_choice("action", config.action, ACTIONS)
    action = _learner_action(config)
    if config.algo == "dqn" and action != "discrete":
        raise ValueError(f"--algo dqn needs --action discrete (the meta-actions), got --action {action!r}")
    if config.bc_expert is not None:
        from goop.imitation import expert_behaviour

        expert_behaviour(config.bc_expert)
        if config.algo != "ppo" or action != "unit" or config.vec != "batched" or config.init is not None:
            raise ValueError(f"--bc-expert {config.bc_expert!r} clones into a fresh PPO policy with unit actions on "
                             f"the batched games: got --algo {config.algo!r}, --action {action!r}, --vec "
                             f"{config.vec!r}, --init {config.init!r}")
        check_integers(config, ("bc_steps", "bc_epochs"))
        check_integers(config, ("bc_rounds",), minimum=0)
        if not (0.0 < config.bc_std < float("inf")):
            raise ValueError(f"--bc-std must be a finite number > 0, got {config.bc_std!r}")
    if config.bc_partners is not None:
        _check_partners(config)
    if config.algo == "sac" and action != "unit":
        raise ValueError(f"--algo sac needs --action unit (a Box), got --action {action!r}")
    if config.tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        raise ValueError(f"--tensorboard {config.tensorboard!r} needs the tensorboard package "
                         "(pip install tensorboard), which is not installed")


def _check_partners(config: TrainConfig) -> None:
    """``--bc-partners``: with ``--bc-expert`` (it labels), teams of known agents and policies, the
    games' variations below the validation and held-out seeds."""
    from agents.base import others_from
    from goop_env.env import GoopEnv

    if config.bc_expert is None:
        raise ValueError(f"--bc-partners {config.bc_partners!r} needs --bc-expert (the driver that labels the states)")
    check_integers(config, ("bc_partner_episodes",))
    check_integers(config, ("bc_partner_rounds",), minimum=0)
    teams = _partner_teams(config)
    if len(teams) == 1:
        raise ValueError(f"--bc-partners must name at least one team (AGENT=POLICY,...), got {config.bc_partners!r}")
    env = GoopEnv(resolve_scenario(config.scenario))
    for team in teams[1:]:  # an unknown agent or policy fails here, before training (--others is checked apart)
        try:
            others_from(team, config.agent)(env)
        except ValueError as err:
            raise ValueError(f"--bc-partners team {team!r}: {err}") from None
    last = _partner_seed(config) + (config.bc_partner_rounds + 1) * len(teams) * config.bc_partner_episodes
    if last > min(HELD_OUT_SEED, VALIDATION_SEED):
        raise ValueError(f"--bc-partners plays the variations {_partner_seed(config)}..{last - 1}, which reach the "
                         f"held-out ({HELD_OUT_SEED}..) or validation ({VALIDATION_SEED}..) ones: fewer "
                         f"--bc-partner-rounds or --bc-partner-episodes, or a smaller --seed")


def _partner_teams(config: TrainConfig) -> list[str]:
    """The teams of the DAgger among partners: the training cars (``--others``: their games keep
    what the policy learned there), then ``--bc-partners``' policy assignments, separated by ``;``."""
    from agents.base import split_teams

    return [config.others, *split_teams(config.bc_partners)]


def _partner_seed(config: TrainConfig) -> int:
    """The first variation of the games among partners (:data:`goop.imitation.PARTNER_SEED` + seed)."""
    from goop.imitation import PARTNER_SEED

    return PARTNER_SEED + config.seed


def _n_envs(config: TrainConfig) -> int:
    """The number of training games: ``--n-envs``, or the algorithm's default."""
    return config.n_envs or _DEFAULT_N_ENVS[config.algo]


def _learner_action(config: TrainConfig) -> str:
    """The learner's action type: ``--action``, or discrete for DQN and unit otherwise."""
    return config.action or ("discrete" if config.algo == "dqn" else "unit")


def hyperparameters(config: TrainConfig, n_envs: int) -> dict[str, Any]:
    """The algorithm's hyperparameters, overridden by ``config.hyperparameters``. PPO: rollouts of
    ``n_steps`` per game (at most 128 with 16 games or more, 512 otherwise, at least 16: episodes are
    80 steps), minibatches of an eighth of a rollout (64..1024 samples), 5 epochs; SAC and DQN:
    SB3's defaults with a 200k replay buffer (DQN: one gradient step per vector step, exploration
    over the first 20 % of the steps, target updates every 2 000 steps)."""
    if config.algo == "ppo":
        n_steps = max(16, min(128 if n_envs >= 16 else 512, config.timesteps // n_envs))
        batch = min(1024, max(64, n_steps * n_envs // 8))
        base = {"n_steps": n_steps, "batch_size": batch, "n_epochs": 5, **PPO_DEFAULTS}
    elif config.algo == "dqn":
        base = {"learning_rate": 1e-4, "buffer_size": 200_000, "learning_starts": min(10_000, config.timesteps // 10),
                "batch_size": 128, "gamma": 0.99, "train_freq": 1, "gradient_steps": 1,
                "target_update_interval": 2_000, "exploration_fraction": 0.2, "exploration_final_eps": 0.05}
    else:
        base = {"learning_rate": 3e-4, "buffer_size": 200_000, "learning_starts": min(1000, config.timesteps // 2),
                "batch_size": 256, "gamma": 0.99, "tau": 0.005}
    return {**base, **config.hyperparameters}


def _merit(entry: dict[str, Any]) -> tuple[float, float]:
    """What ``--keep best`` maximises over the validation evaluations."""
    return entry["goal_rate"] - entry["collision_rate"], entry["mean_return"]


def _fine_tuned(cls: Any, config: TrainConfig, venv: Any, hyper: dict[str, Any]) -> Any:
    """The model ``config.init`` (a ``goop train`` model of the same algorithm, observation and
    action type) on ``venv``, with this run's hyperparameters ``hyper`` (but its network's), its
    observation statistics the model's."""
    import numpy as np

    norm = _init_config(config)["obs_normalization"]
    # the spaces of this run's task (their shapes are the model's; their bounds follow the road)
    run = {k: v for k, v in hyper.items() if k != "policy_kwargs"}
    spaces = {"observation_space": venv.observation_space, "action_space": venv.action_space}
    model = cls.load(str(config.init), env=venv, device="cpu", custom_objects={**run, **spaces})
    model.set_random_seed(config.seed)
    venv.obs_rms.mean, venv.obs_rms.var = np.asarray(norm["mean"]), np.asarray(norm["var"])
    return model


def _init_config(config: TrainConfig) -> dict[str, Any]:
    """The JSON of the ``--init`` model, checked to fit this run (``ValueError`` naming it otherwise)."""
    from agents.learned import config_path, model_file

    path = config_path(model_file(config.init))
    saved = json.loads(path.read_text()) if path.is_file() else {}
    for key, want in (("algo", config.algo), ("observation", config.observation),
                      ("action", _learner_action(config))):
        if saved.get(key) != want:
            raise ValueError(f"--init {config.init!r} was trained with {key} {saved.get(key)!r} (its {str(path)!r}); "
                             f"this run uses {want!r}")
    if "obs_normalization" not in saved:
        raise ValueError(f"--init {config.init!r}: {str(path)!r} has no observation statistics (not a goop train model)")
    return saved


def _normalization(venv: Any) -> dict[str, Any]:
    """A ``VecNormalize``'s observation statistics as a model's JSON records them."""
    rms = venv.obs_rms
    return {"mean": rms.mean.tolist(), "var": rms.var.tolist(), "clip": float(venv.clip_obs), "epsilon": float(venv.epsilon)}


def _curve_rows(history: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**{k: e.get(k, "") for k in CURVE_FIELDS}, "final": int(bool(e.get("final")))} for e in history]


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


"""A single-agent Gymnasium view of the game, and SuperSuit parameter sharing over all agents.

``SingleAgentEnv(scenario, agent="ambulance", others=...)``: one agent (the *learner*) acts
through ``step(action)``; every other agent follows a fixed, already-built policy (scripted, a
planner, or a trained model: anything with ``reset(seed)`` and ``act(observation)``), given as a
mapping ``{agent: policy}`` or as a callable ``others(game) -> {agent: policy}`` that builds them
for the wrapped :class:`~goop_env.env.GoopEnv` (``agents.base.others_from("scripted:yield",
learner)`` builds one from policy names).

Spaces: the game's own (:class:`~goop_env.env.GoopEnv`), for the learner's agent:

- **action**: the ``action`` type (default ``"unit"``: ``Box(-1, 1, (m,), float32)``, rescaled
  affinely to the model's control bounds by :func:`~goop_env.actions.from_unit_action`,
  ``u = low + (a + 1) / 2 * (high - low)``, so ``a = -1`` is ``control_low``, ``a = +1`` is
  ``control_high`` and ``a = 0`` their midpoint, zero control for the symmetric bounds of both
  built-in models; actions outside ``[-1, 1]`` are clipped). ``action="discrete"`` gives the
  meta-actions (DQN), ``"continuous"`` control units. The whole game uses this type: the other
  agents' scripted drivers and planners emit it too. A wrong shape, a non-finite value or a
  discrete action out of range raises ``ValueError`` naming the agent.
- **observation**: the ``observation`` type (default: the scenario's, ``"full"``: its own
  vehicle first, then the others, role flags, its goal and the time, shape ``(N * (n + 1) + 3,)``;
  ``"kinematics"`` and ``"occupancy"`` are normalised, ego-relative views), ``float32`` with
  finite bounds. No scaling happens here: training normalises observations with
  ``VecNormalize`` and ships its statistics beside the model (see ``goop train``).

Reward: the learner's environment reward unchanged (:mod:`goop_env.outcomes` states it):
``-sum_k 2^(K-k) h_k / (h_k + c_k)`` per step (:meth:`~goop_env.preferences.Preference.reward`),
with ``h_k = sqrt(v_k)`` the size of its level-k violation in the objective's unit and ``c_k`` the
objective's scale (highest priority weighted most), the ambulance's ``+2^K * T_g`` when it crosses
its goal line and ``-2^(K+1) * T_g`` for a crash. Termination and truncation are the game's: a
collision terminates, the game length ``T_g`` truncates. ``info`` (of ``reset`` and every
``step``) is the learner's ``infos`` entry of :class:`~goop_env.env.GoopEnv`: per-level
``violations`` (its ``(K,)`` array, level 1 first), ``violations_padded``, ``collision``,
``goal_distance`` [m], ``goal_reached``, ``lane``, ``on_road``, ``off_limits``, ``progress``
(0..1), ``outcome`` (``""`` but at the episode's last step: ``success``, ``collision``,
``off_road`` or ``timeout``, :mod:`goop_env.outcomes`) and ``is_success`` (``bool``, False until
a successful last step: Gymnasium's and SB3's convention).

Optional progress shaping (``progress_shaping=c > 0``, off by default): the reward above is
nearly flat far from the goal (``reach_goal``'s normalised violation is ~1 at 100 m and more),
so for training one may add the potential-based term ``shaping_gamma * Phi(s') - Phi(s)`` with
``Phi(s) = -c * goal_distance(s)`` [c per metre] (Ng, Harada & Russell 1999). With
``shaping_gamma = 1`` (the default) it is ``c`` times the step's progress towards the goal and
sums to ``c`` times the episode's net progress; with the learner's discount it leaves the optimal
policies of the discounted problem unchanged, but then also pays ``c * (1 - gamma) * distance``
per step for staying far away.

Optional goal bonus (``goal_bonus=b > 0``, off by default): ``b`` is added once per episode, at
the first step at which the learner reaches its goal (the environment's goal rule,
``info["goal_reached"]``). The environment's reward only sees the distance, and its ``reach_goal``
term is nearly flat within a few metres of the goal (``2 h / (h + 100)`` for ``h`` metres
beyond the tolerance), so it hardly tells passing through the goal from passing 3 m beside it;
the bonus rewards the level-1 preference itself being met (zero violation). It is not
potential-based: it is a training signal, never part of an evaluation.

With either option ``info["env_reward"]`` is the environment's own reward; evaluations always use
the environment's own metrics.

Randomised starts: the learner views (:class:`SingleAgentEnv`, :func:`shared_vec_env`, and
:class:`~goop_env.vector.GoopLearnerVecEnv` / :func:`~goop_env.vector.sb3_vec_env`) sample a Monte
Carlo variation of the initial states (:meth:`~goop_env.scenarios.Scenario.sample`: positions and
speeds within the scenario's ``perturbation``) at every reset by default
(:data:`LEARNER_PERTURB`), from the generator that ``reset(seed=...)`` seeds, so a learner does not
overfit one start; ``perturb=False`` (or ``reset(options={"perturb": False})``) plays the
scenario's exact start, which :class:`~goop_env.env.GoopEnv` and ``parallel_env`` do unless asked.

Seeding: ``reset(seed=s)`` seeds the environment with ``s`` and every other policy with a seed
drawn from the wrapper's own generator (seeded by ``s``), so a seeded reset replays exactly.

:func:`shared_vec_env` is the parameter-sharing route: SuperSuit turns the parallel env into a
vector env with one entry per agent (all agents share one policy; the role flag in the
observation tells the ambulance from the cars, and the identical spaces need no padding). Each
entry's info is its agent's ``infos`` entry; at an episode's last step it is that step's, with its
``outcome`` and ``is_success`` (SuperSuit's autoreset would merge the next episode's reset infos
over it), plus ``terminal_observation``.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import gymnasium as gym
import numpy as np

from goop_env.actions import ActionType, OwnActions, from_unit_action, to_unit_action
from goop_env.env import GoopEnv
from goop_env.observations import ObservationType
from goop_env.policy import Policy
from goop_env.scenarios import Scenario

__all__ = ["SingleAgentEnv", "Others", "shared_vec_env", "fixed_shape_infos", "to_unit_action", "from_unit_action",
           "LEARNER_PERTURB", "check_training_reward"]

# the learner views' default: a Monte Carlo variation of the initial states at every reset
LEARNER_PERTURB = True

# the other agents' policies: a mapping agent -> Policy, or a callable building it from the GoopEnv
Others = Mapping[str, Policy] | Callable[[GoopEnv], Mapping[str, Policy]]


def check_training_reward(progress_shaping: float, shaping_gamma: float, goal_bonus: float = 0.0) -> None:
    """The learner views' training-reward options, or a ``ValueError`` naming the bad one."""
    if not (np.isfinite(progress_shaping) and progress_shaping >= 0.0):
        raise ValueError(f"progress_shaping must be a finite number >= 0, got {progress_shaping!r}")
    if not (0.0 < shaping_gamma <= 1.0):
        raise ValueError(f"shaping_gamma must be in (0, 1], got {shaping_gamma!r}")
    if not (np.isfinite(goal_bonus) and goal_bonus >= 0.0):
        raise ValueError(f"goal_bonus must be a finite number >= 0, got {goal_bonus!r}")


class SingleAgentEnv(gym.Env):
    """One agent of a :class:`GoopEnv` learns, the others follow fixed policies (module docstring).

    Args:
        scenario: a built-in scenario name or a :class:`Scenario`.
        agent: the learner's agent id.
        others: the other agents' policies (see :data:`Others`), one for every other agent.
        perturb: sample a Monte Carlo variation of the initial states at every reset (default
            :data:`LEARNER_PERTURB`, true; False: the scenario's exact start).
        max_cycles: overrides the game length ``T_g`` [steps].
        render_mode: ``None`` or ``"rgb_array"``.
        observation: the observation type (:mod:`goop_env.observations`; None: the scenario's,
            ``"full"`` unless it says otherwise).
        action: the action type of the learner and of the game (:mod:`goop_env.actions`; default
            ``"unit"``).
        progress_shaping, shaping_gamma: the optional potential-based shaping (module docstring).
        goal_bonus: the optional goal bonus (module docstring; 0: off).
        learner_action: the learner's own action type when it differs from the game's
            (:class:`~goop_env.actions.OwnActions`; e.g. ``"discrete"`` meta-actions for DQN
            while the other agents drive in control units, exactly as in any game; None: the
            game's ``action``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Scenario,
        agent: str,
        others: Others,
        *,
        perturb: bool = LEARNER_PERTURB,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        progress_shaping: float = 0.0,
        shaping_gamma: float = 1.0,
        observation: str | ObservationType | None = None,
        action: str | ActionType = "unit",
        learner_action: str | ActionType | None = None,
        goal_bonus: float = 0.0,
    ):
        check_training_reward(progress_shaping, shaping_gamma, goal_bonus)
        self.progress_shaping, self.shaping_gamma = float(progress_shaping), float(shaping_gamma)
        self.goal_bonus = float(goal_bonus)
        self.game = GoopEnv(scenario, render_mode=render_mode, perturb=perturb, max_cycles=max_cycles,
                            observation=observation, action=action)
        if agent not in self.game.possible_agents:
            raise ValueError(f"unknown learner agent {agent!r}; expected one of {self.game.possible_agents}")
        self.agent = agent
        self.render_mode = render_mode
        self.metadata = {**SingleAgentEnv.metadata, "render_fps": self.game.metadata["render_fps"]}
        self.other_agents = [a for a in self.game.possible_agents if a != agent]
        self.others = self._build_others(others)
        self.low = np.asarray(self.game.model.control_low, dtype=float)
        self.high = np.asarray(self.game.model.control_high, dtype=float)
        self.own_actions = None if learner_action is None else OwnActions(learner_action, self.game)
        self.action_space = self.game.action_space(agent) if self.own_actions is None else self.own_actions.space
        self.observation_space = self.game.observation_space(agent)
        self._last_obs: dict[str, np.ndarray] = {}

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (a Monte Carlo variation when perturbing)."""
        return self.game.scenario

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        super().reset(seed=seed)
        observations, infos = self.game.reset(seed=seed, options=options)  # seed None: its generator goes on
        for policy in self.others.values():
            policy.reset(int(self.np_random.integers(2**31)))
        self._last_obs = observations
        if self.own_actions is not None:
            self.own_actions.reset(self.game, self.game.x.T[:, :, None])
        self._distance = float(infos[self.agent]["goal_distance"])
        self._bonus_paid = False
        return self._obs(observations[self.agent]), infos[self.agent]

    def step(self, action: Any):
        if not self.game.agents:
            raise ValueError(f"episode of agent {self.agent!r} is over; call reset() before step()")
        if self.own_actions is not None:  # validated and mapped by the learner's own type
            action = self.own_actions.to_game(self.game, self.agent, np.asarray(action)[None], self.game.x.T[:, :, None])[0]
        actions = {self.agent: action}  # validated and mapped by the game's action type
        for other, policy in self.others.items():
            actions[other] = policy.act(self._last_obs[other])
        observations, rewards, terminations, truncations, infos = self.game.step(actions)
        self._last_obs = observations
        info = infos[self.agent]
        reward = float(rewards[self.agent])
        if self.progress_shaping > 0.0 or self.goal_bonus > 0.0:
            info = {**info, "env_reward": reward}
        if self.progress_shaping > 0.0:
            distance = float(info["goal_distance"])
            reward += self.progress_shaping * (self._distance - self.shaping_gamma * distance)
            self._distance = distance
        if self.goal_bonus > 0.0 and info["goal_reached"] and not self._bonus_paid:
            reward += self.goal_bonus
            self._bonus_paid = True
        return (
            self._obs(observations[self.agent]),
            reward,
            bool(terminations[self.agent]),
            bool(truncations[self.agent]),
            info,
        )

    def render(self):
        return self.game.render()

    def close(self) -> None:
        self.game.close()

    # -- helpers ----------------------------------------------------------------------------

    def _obs(self, observation: np.ndarray) -> np.ndarray:
        return observation  # already float32, in the space

    def _build_others(self, others: Others) -> dict[str, Policy]:
        if callable(others) and not isinstance(others, Mapping):
            built = dict(others(self.game))
        elif isinstance(others, Mapping):
            built = dict(others)
        else:
            raise ValueError(f"others must be a mapping agent -> policy or a callable building one, got {others!r}")
        unknown = sorted(set(built) - set(self.other_agents))
        if unknown:
            raise ValueError(f"policies given for agent(s) {unknown}, which are not other agents of learner {self.agent!r}")
        missing = [a for a in self.other_agents if a not in built]
        if missing:
            raise ValueError(f"no policy for other agent(s) {missing} of learner {self.agent!r}")
        for a, p in built.items():
            if not isinstance(p, Policy):
                raise ValueError(f"policy for agent {a!r} must have act() and reset(), got {p!r}")
        return {a: built[a] for a in self.other_agents}


def shared_vec_env(
    scenario: str | Scenario = "highway",
    n_envs: int = 1,
    *,
    perturb: bool = LEARNER_PERTURB,
    max_cycles: int | None = None,
    num_cpus: int = 0,
    base_class: str = "stable_baselines3",
):
    """Parameter sharing through SuperSuit: ``n_envs`` copies of the parallel env, each agent an
    entry of one vector env (``n_envs * N`` entries) acting with one shared policy.

    Observations and actions are the parallel env's own (``float32``, the default types: full
    observations, actions in control units); ``perturb`` (default :data:`LEARNER_PERTURB`, true):
    a Monte Carlo variation at every reset.
    ``base_class="stable_baselines3"`` returns an SB3 ``VecEnv``."""
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
    import supersuit as ss

    vec = ss.pettingzoo_env_to_vec_env_v1(_final_step_infos(GoopEnv(scenario, perturb=perturb, max_cycles=max_cycles)))
    if base_class != "stable_baselines3":
        return ss.concat_vec_envs_v1(vec, n_envs, num_cpus=num_cpus, base_class=base_class)
    return _seedable_sb3(ss.concat_vec_envs_v1(vec, n_envs, num_cpus=num_cpus, base_class="gymnasium"))


def _final_step_infos(env: Any) -> Any:
    """The parallel env ``env`` whose reset right after an episode ended returns empty infos:
    SuperSuit's autoreset merges the reset infos over the last step's, which then keep their
    ``outcome`` and ``is_success``. Any other reset returns ``env``'s infos."""
    from pettingzoo.utils import BaseParallelWrapper

    class FinalStepInfos(BaseParallelWrapper):
        _ended = False

        def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None):
            observations, infos = super().reset(seed=seed, options=options)
            if self._ended:
                infos, self._ended = {a: {} for a in infos}, False
            return observations, infos

        def step(self, actions: Mapping[str, Any]):
            out = super().step(actions)
            self._ended = not self.env.agents
            return out

        def state(self) -> np.ndarray:
            return self.env.state()

    return FinalStepInfos(env)


def _seedable_sb3(venv: Any) -> Any:
    """SuperSuit's SB3 wrapper, plus the ``seed()`` SB3 calls when a model gets a ``seed`` (its
    own forwards to the concatenated env, which has none): the seed goes to the next reset."""
    from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

    class SeedableSB3VecEnv(SB3VecEnvWrapper):
        _next_seed: int | None = None

        def seed(self, seed: int | None = None) -> list[int | None]:
            self._next_seed = seed
            return [None if seed is None else seed + i for i in range(self.num_envs)]

        def reset(self, seed: int | None = None, options: Any = None):
            seed, self._next_seed = (self._next_seed if seed is None else seed), None
            observations, self.reset_infos = self.venv.reset(seed=seed, options=options)
            return observations

    return SeedableSB3VecEnv(venv)


def fixed_shape_infos(env: Any) -> Any:
    """The parallel env ``env`` with ``infos`` of one shape for every agent, for libraries that
    stack all agents in one group (TorchRL's ``PettingZooWrapper`` with
    ``MarlGroupMapType.ALL_IN_ONE_GROUP``, BenchMARL): ``violations`` (length K, which differs
    between players) is left out, ``violations_padded`` (length K_max, zeros for the levels a
    player does not have) carries the same numbers, and the ``outcome`` (a string) is given as
    ``outcome_index``, its index in :data:`goop_env.outcomes.OUTCOMES` (-1 while the episode
    runs): every value a number or an array of one shape. Everything else is ``env``'s."""
    from pettingzoo.utils import BaseParallelWrapper

    class FixedShapeInfos(BaseParallelWrapper):
        def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None):
            observations, infos = super().reset(seed=seed, options=options)
            return observations, _fixed(infos)

        def step(self, actions: Mapping[str, Any]):
            *out, infos = super().step(actions)
            return (*out, _fixed(infos))

        def state(self) -> np.ndarray:
            return self.env.state()

    return FixedShapeInfos(env)


def _fixed(infos: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    from goop_env.outcomes import OUTCOMES

    out = {}
    for a, info in infos.items():
        fixed = {k: v for k, v in info.items() if k not in ("violations", "outcome")}
        fixed["outcome_index"] = OUTCOMES.index(info["outcome"]) if info["outcome"] else -1
        out[a] = fixed
    return out

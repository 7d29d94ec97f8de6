"""goop as a BenchMARL task (needs ``benchmarl``, which brings TorchRL; not a goop dependency)::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from goop.benchmarl import GoopTask

    task = GoopTask.HIGHWAY.get_task(config={"perturb": True})
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml()).run()

One task per scenario with a PettingZoo ID (``goop_env.REGISTERED_IDS``: ``HIGHWAY``, ``CITY``,
``OVERTAKE``, ``OVERTAKE_K2``, ``HIGHWAY_TRAFFIC``, ``HIGHWAY_WIDE``, ``HIGHWAY_DENSE``). The environment is TorchRL's ``PettingZooWrapper`` around
:func:`goop_env.parallel_env` with all agents in one group ``agents`` (identical spaces, the role
inside the observation) and the fixed-shape infos (:func:`goop_env.wrappers.fixed_shape_infos`:
``violations_padded``), the global state as ``state``. ``config`` holds
:func:`~goop_env.parallel_env`'s keywords (``perturb``, ``max_cycles``, ``observation``); the
action type follows BenchMARL's ``continuous_actions`` (``"unit"`` actions in ``[-1, 1]``, or
the discrete meta-actions).
"""

from __future__ import annotations

from typing import Any, Callable

from benchmarl.environments.common import Task
from benchmarl.environments.pettingzoo.common import PettingZooClass

__all__ = ["GoopTask", "GoopClass"]


class GoopClass(PettingZooClass):
    """The BenchMARL task class of a goop scenario (module docstring); the specs are
    BenchMARL's PettingZoo ones."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any) -> Callable[[], Any]:
        from torchrl.envs import MarlGroupMapType, PettingZooWrapper

        import goop_env
        from goop_env.wrappers import fixed_shape_infos

        scenario, config = _scenario(self.name), dict(self.config)
        action = "unit" if continuous_actions else "discrete"

        def make() -> Any:
            env = fixed_shape_infos(goop_env.parallel_env(scenario, action=action, **config))
            return PettingZooWrapper(env=env, group_map=MarlGroupMapType.ALL_IN_ONE_GROUP, return_state=True,
                                     categorical_actions=True, seed=seed, device=device)

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return True

    def has_state(self) -> bool:
        return True

    def has_render(self, env: Any) -> bool:
        return False

    def max_steps(self, env: Any) -> int:
        from goop_env.scenarios import get_scenario

        return int(self.config.get("max_cycles") or get_scenario(_scenario(self.name)).T_g)

    @staticmethod
    def env_name() -> str:
        return "goop"


class GoopTask(Task):
    """goop's BenchMARL tasks; ``get_task(config)`` (no YAML files: ``config`` defaults to ``{}``)."""

    HIGHWAY = None
    CITY = None
    OVERTAKE = None
    OVERTAKE_K2 = None
    HIGHWAY_TRAFFIC = None
    HIGHWAY_WIDE = None
    HIGHWAY_DENSE = None

    @staticmethod
    def associated_class() -> type:
        return GoopClass

    def get_task(self, config: dict[str, Any] | None = None) -> GoopClass:
        return GoopClass(name=self.name, config=dict(config or {}))


def _scenario(task_name: str) -> str:
    from goop_env import REGISTERED_IDS

    scenarios = {scenario.upper().replace("-", "_"): scenario for scenario in REGISTERED_IDS.values()}
    if task_name not in scenarios:
        raise ValueError(f"unknown goop BenchMARL task {task_name!r}; expected one of {sorted(scenarios)}")
    return scenarios[task_name]

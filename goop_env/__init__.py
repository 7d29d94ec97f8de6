"""goop: games of ordered preference on the road, as a PettingZoo parallel environment.

>>> from goop_env import parallel_env
>>> env = parallel_env("highway")
>>> observations, infos = env.reset(seed=0)

Submodules: ``goop_env.env``, ``observations`` and ``actions`` (the observation and action
types), ``scenarios``, ``dynamics``, ``road``, ``preferences``, ``outcomes``, ``referee`` (the rules
of a step after the dynamics, the single and the batched env's), ``rollout`` (the episode loop and
its record), ``wrappers`` (learner views), ``files``,
``policy`` are loaded with the package; ``goop_env.vector`` (the batched env and its learner
views) on import; ``goop_env.rendering`` (pygame, highway-env) on first
``render()`` or import.

Registered IDs (``pettingzoo.make("parallel", ID)``, pettingzoo 1.27 or later; older versions
have no registry and the environment works without it): ``goop/Highway-v1``, ``goop/City-v1``,
``goop/Overtake-v1``, ``goop/OvertakeK2-v1``, ``goop/HighwayTraffic-v1``, ``goop/HighwayWide-v1``,
``goop/HighwayDense-v1`` (the task levels of the highway family: ``goop_env.scenarios.LEVELS``).
The Gymnasium IDs of the single-agent learner views (``goop/HighwayAmbulance-v1``, ...) are
registered by ``import goop`` (their other agents' policies are built by ``agents``, which this
package does not import).
"""

from goop_env import (actions, dynamics, files, observations, policy, preferences, road, rollout,  # noqa: F401
                      scenarios, wrappers)
from goop_env.env import GoopEnv, env, joint_state, parallel_env, raw_env
from goop_env.scenarios import SCENARIOS, Scenario, get_scenario, load_scenario

__all__ = ["GoopEnv", "env", "parallel_env", "raw_env", "joint_state", "Scenario", "SCENARIOS",
           "get_scenario", "load_scenario", "REGISTERED_IDS"]

REGISTERED_IDS = {
    "goop/Highway-v1": "highway",
    "goop/City-v1": "city",
    "goop/Overtake-v1": "overtake",
    "goop/OvertakeK2-v1": "overtake-k2",
    "goop/HighwayTraffic-v1": "highway-traffic",
    "goop/HighwayWide-v1": "highway-wide",
    "goop/HighwayDense-v1": "highway-dense",
}


def _register() -> None:
    try:
        import pettingzoo
    except ImportError:  # pragma: no cover
        return
    if not hasattr(pettingzoo, "register"):  # older pettingzoo without a registry
        return
    registry = getattr(pettingzoo, "parallel_registry", {})
    for env_id, scenario in REGISTERED_IDS.items():
        if env_id in registry:
            continue
        pettingzoo.register("parallel", env_id, entry_point="goop_env.env:parallel_env", kwargs={"scenario": scenario})
        pettingzoo.register("aec", env_id, entry_point="goop_env.env:env", kwargs={"scenario": scenario})


_register()

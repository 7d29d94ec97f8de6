"""Environment speed: parallel-API steps per second of ``goop/Highway-v1`` next to highway-env's own
``two-way-v0`` (policy and simulation frequency 10 Hz), and the batched env
(:mod:`goop_env.vector`) at B = 1, 64, 256, 1024 games, in one run.

    PYTHONPATH=. python scripts/bench_env.py            # 20,000 goop steps, 2,000 highway-env steps, 3 repeats
    PYTHONPATH=. python scripts/bench_env.py --quick    # a few seconds

(``PYTHONPATH=.`` from a checkout's root measures that checkout's ``goop_env``, not the installed one.)

goop's actions: random acceleration (uniform in the control box) and zero steering, drawn before
the timed loop (random steering leaves the 2.2 m lanes of ``highway`` within about ten steps, so
the episodes would be all resets). highway-env's: random meta-actions from its action space.

A "step" is one call of ``step`` (all three agents advance by dt = 0.1 s in goop; the ego vehicle
and the traffic advance by 0.1 s in highway-env); resets are inside the timed loop (a goop
episode ends at a crash or after T_g = 180 steps). For the batched env a "joint step" is one
game's step (B per call): its rate is B times the calls per second (autoreset inside the timed
loop). Each repeat times goop and highway-env in turn; the best of the repeats is reported for
each env, and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def random_controls(model, rng: np.random.Generator, size: tuple[int, ...]) -> np.ndarray:
    """Controls ``(*size, m)``: uniform in the control box, the steering (if any) zero."""
    u = rng.uniform(model.control_low, model.control_high, size + (model.control_dim,))
    if "steer" in model.control_names:
        u[..., model.control_names.index("steer")] = 0.0
    return u


def goop_rate(steps: int) -> float:
    from goop_env import parallel_env

    env = parallel_env("highway")
    rng = np.random.default_rng(0)
    controls = random_controls(env.model, rng, (steps, len(env.possible_agents)))
    actions = [dict(zip(env.possible_agents, row)) for row in controls]
    env.reset(seed=0)
    t0 = time.perf_counter()
    for act in actions:
        if not env.agents:
            env.reset()
        env.step(act)
    return steps / (time.perf_counter() - t0)


def batched_rate(B: int, joint_steps: int) -> float:
    from goop_env.vector import GoopVectorEnv

    env = GoopVectorEnv("highway", B)
    rng = np.random.default_rng(0)
    calls = max(joint_steps // B, 20)
    actions = [{a: random_controls(env.model, rng, (B,)) for a in env.possible_agents} for _ in range(min(calls, 64))]
    env.reset(seed=0)
    t0 = time.perf_counter()
    for k in range(calls):
        env.step(actions[k % len(actions)])
    return calls * B / (time.perf_counter() - t0)


def highway_env_rate(steps: int) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the envs)

    env = gym.make("two-way-v0", config={"policy_frequency": 10, "simulation_frequency": 10})
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for act in actions:
        _, _, terminated, truncated, _ = env.step(act)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer steps (a few seconds)")
    parser.add_argument("--repeats", type=int, default=None)
    args = parser.parse_args(argv)
    goop_steps, he_steps = (5000, 500) if args.quick else (20000, 2000)
    repeats = args.repeats or (2 if args.quick else 3)
    goop = he = 0.0
    for _ in range(repeats):  # in turn, so that both see the machine in the same state
        goop, he = max(goop, goop_rate(goop_steps)), max(he, highway_env_rate(he_steps))
    batched = {B: max(batched_rate(B, 50 * goop_steps if B > 1 else goop_steps // 4) for _ in range(repeats))
               for B in (1, 64, 256, 1024)}
    print(f"goop/Highway-v1 (3 agents, parallel API): {goop:12,.0f} steps/s")
    print(f"highway-env two-way-v0 (10 Hz):          {he:12,.0f} steps/s")
    print(f"ratio goop / highway-env:                {goop / he:12.1f}x")
    for B, rate in batched.items():
        print(f"batched goop_env.vector, B = {B:4d}:        {rate:12,.0f} joint steps/s  "
              f"({rate / goop:6.1f}x the single env, {rate / he:7.0f}x highway-env)")
    top = batched[1024]
    print(f"targets: >= 20,000 steps/s ({'met' if goop >= 20000 else 'NOT met'}), "
          f">= 30x highway-env ({'met' if goop / he >= 30 else 'NOT met'}); batched at B = 1024: "
          f">= 1,000,000 joint steps/s ({'met' if top >= 1e6 else 'NOT met'}), "
          f">= 30x the single env ({'met' if top / goop >= 30 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

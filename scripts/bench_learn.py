"""Learning throughput: SB3 PPO ``learn()`` learner steps per second on the batched VecEnv
(:func:`goop_env.vector.sb3_vec_env`, batched scripted drivers for the other agents) against
``DummyVecEnv`` and ``SubprocVecEnv`` of single :class:`~goop_env.wrappers.SingleAgentEnv` (the
``scripted:yield`` drivers, each wrapped in ``Monitor``), with the same ``n_envs`` and the same
hyperparameters, in one run (``goop/Highway-v1``, the ambulance learns, unit actions, full
observations, one torch thread).

    python scripts/bench_learn.py            # 3 x 65,536 learner steps per env kind
    python scripts/bench_learn.py --quick    # about a minute
    python scripts/bench_learn.py --sweep 16,32,64,128   # batched only, goop train's PPO defaults per n_envs

``--sweep`` measures the batched VecEnv alone at each ``n_envs``, with the hyperparameters
``goop train`` would use there (:func:`goop.training.hyperparameters`: ``n_steps``, ``batch_size``,
``n_epochs`` depend on ``n_envs``), on ``goop train``'s default game (kinematics observations,
``car_0=scripted:yield,car_1=scripted:lane``, Monte Carlo variations): what picks the default
``--n-envs`` of PPO.

A learner step is one step of one env copy; the rate is the steps ``learn()`` took divided by
its wall time (the model is built before the clock starts).
"""

from __future__ import annotations

import argparse
import time


def rate(kind: str, n_envs: int, timesteps: int, hyper: dict, game: dict | None = None,
         others: str = "scripted:yield") -> float:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from agents.base import batched_others_from, others_from
    from goop_env.vector import sb3_vec_env
    from goop_env.wrappers import SingleAgentEnv

    torch.set_num_threads(1)
    if kind == "batched":
        venv = sb3_vec_env("highway", "ambulance", batched_others_from(others, "ambulance"), n_envs, **(game or {}))
    else:
        others = others_from("scripted:yield", "ambulance")
        makers = [lambda: Monitor(SingleAgentEnv("highway", "ambulance", others)) for _ in range(n_envs)]
        venv = DummyVecEnv(makers) if kind == "dummy" else SubprocVecEnv(makers, start_method="fork")
    venv.seed(0)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hyper)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    elapsed = time.perf_counter() - t0
    steps = model.num_timesteps
    venv.close()
    return steps / elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer steps, one repeat")
    parser.add_argument("--n-envs", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument("--sweep", default=None, metavar="N,N,...",
                        help="batched only, at these n_envs, with goop train's PPO defaults")
    args = parser.parse_args(argv)
    if args.sweep:
        return sweep([int(v) for v in args.sweep.split(",")], args.repeats or 1, args.quick)
    n = args.n_envs
    hyper = {"n_steps": 256, "batch_size": 1024, "n_epochs": 4, "learning_rate": 3e-4, "gamma": 0.99}
    timesteps = (2 if args.quick else 16) * hyper["n_steps"] * n
    repeats = args.repeats or (1 if args.quick else 3)
    rates = {kind: max(rate(kind, n, timesteps, hyper) for _ in range(repeats))
             for kind in ("batched", "dummy", "subproc")}
    print(f"PPO learn(), n_envs = {n}, {timesteps:,} learner steps, hyperparameters {hyper}")
    for kind, value in rates.items():
        print(f"  {kind:8s} {value:10,.0f} learner steps/s")
    best = max(rates["dummy"], rates["subproc"])
    print(f"batched / best of dummy, subproc: {rates['batched'] / best:.1f}x "
          f"(target >= 3x: {'met' if rates['batched'] >= 3 * best else 'NOT met'})")
    return 0


def sweep(sizes: list[int], repeats: int, quick: bool) -> int:
    from goop.training import TrainConfig, hyperparameters

    game = {"perturb": True, "observation": "kinematics"}
    print("PPO learn() on the batched VecEnv, goop train's defaults per n_envs (best of "
          f"{repeats}; kinematics, car_0=scripted:yield,car_1=scripted:lane, perturbed)")
    for n in sizes:
        timesteps = (4 if quick else 16) * 128 * max(n, 16)
        hyper = hyperparameters(TrainConfig(timesteps=timesteps), n)
        value = max(rate("batched", n, timesteps, hyper, game, "car_0=scripted:yield,car_1=scripted:lane")
                    for _ in range(repeats))
        print(f"  n_envs {n:4d}: {value:10,.0f} learner steps/s  (n_steps {hyper['n_steps']}, batch_size "
              f"{hyper['batch_size']}, n_epochs {hyper['n_epochs']}; {timesteps:,} steps)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

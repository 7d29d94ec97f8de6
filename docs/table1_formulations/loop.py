"""Closed loop on variation 0 of the study game (T=5, T_l=3, T_g=45) with one baseline config."""
import sys, json, time
import numpy as np
from goop.benchmark import variation_scenario
from goop_env.env import GoopEnv
from goop_env.rollout import rollout
from agents.baseline import BaselineConfig, BaselinePlanner
K = int(sys.argv[1]); cfg = json.loads(sys.argv[2]); Tg = int(sys.argv[3]) if len(sys.argv) > 3 else 45
sc = variation_scenario(K, 0, 0)
env = GoopEnv(sc, max_cycles=Tg)
lm = cfg.pop("lm_options", None)
pl = BaselinePlanner(sc, sc.agents, BaselineConfig(T=5, T_l=3, **cfg), env=env)
if lm: pl.game.lm_options.update(lm)
rec = rollout(env, pl.policies(), seed=0, perturb=False)
st = pl.stats()["stages"]
for s in st:
    r = s["residuals"] or {}
    print(s["step"], s["converged"], f"{s['solve_time']:.2f}s", len(s["rounds"]), {k: f"{v:.1e}" for k, v in r.items()})
times = [s["solve_time"] for s in st]
print(f"K={K} {cfg} lm={lm}: converged {sum(s['converged'] for s in st)}/{len(st)}, mean {np.mean(times):.2f}s max {max(times):.2f}s, build {pl.build_time:.2f}s, collision {any(rec.collision.values())}")

"""The K=2/K=3 single-player instances of tests/test_baseline.py, one formulation and schedule."""
import sys, time, json
from dataclasses import replace
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2] / "tests"))
from test_baseline import _values, _responder
from agents.baseline import CoupledGame
from goop_env.preferences import Preference
from goop_env.scenarios import get_scenario

form = sys.argv[1]; sched = json.loads(sys.argv[2])  # list of [eps, pi]
for third in (None, "comfort"):
    base = get_scenario("overtake-k2")
    levels = [{"name": "speed_limit", "v_max": 8.0}, "reach_goal"] + ([third] if third else [])
    car = replace(base.player("car_0"), velocity=(7.5, 0.0), preference=Preference.of(*levels))
    sc = replace(base, players=(car,))
    T = 4
    game = CoupledGame(sc, T, formulation=form)
    x0 = sc.initial_states()
    w = game.initial_guess(x0); scales = game.scales(w)
    tt = 0
    for eps, pi in sched:
        sol = game.solve(x0, eps, w, pi=pi, scales=scales); tt += sol.time
        r = sol.residuals
        print(f"K={len(levels)} eps={eps:g} pi={pi:g} {sol.status} it={sol.iterations} t={sol.time:.2f} "
              f"stat={r.stationarity:.1e} feas={r.feasibility:.1e} comp={r.complementarity:.1e} conv={r.converged(1e-6)}")
        w = sol.w
        if r.converged(1e-6): break
    flat = _values(sc, "car_0", sol.X["car_0"], sol.U["car_0"])
    br = _responder(sc, "car_0", T, 0, tol=1e-7).respond(x0[0], np.zeros((0, T, 2)), np.zeros((T, 2)))
    seq = _values(sc, "car_0", br.X, br.U)
    print("  flat", np.round(flat, 4), "seq", np.round(seq, 4), "dx", np.max(np.abs(sol.X['car_0'][:, :2]-br.X[:, :2])), f"total {tt:.2f}s")

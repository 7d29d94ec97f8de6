import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# variant A with a tighter fatrop tolerance (the ambulance's lateral position is nearly flat in its reach_goal)
vs=[]
for tol, x1 in itertools.product((1e-6, 1e-8),(60.0, 65.0, 70.0)):
    o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo","solver_options":{"fatrop":{"tol":tol}}}
    vs.append((f"A fatrop tol {tol} x1={x1}", mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=x1, amb_top=14.0, opts=o)))
grid(vs, list(range(6)), sys.argv[1])

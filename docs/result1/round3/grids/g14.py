import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# the ambulance's reach_goal with a lateral weight (experimental objective parameter, not kept)
vs=[]
o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo"}
for lw, x1 in itertools.product((3.0, 10.0, 30.0),(55.0, 60.0, 65.0, 70.0)):
    d = mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=x1, amb_top=14.0, opts=o)
    d["objectives"]["ambulance"]["reach_goal"] = {"lateral_weight": lw}
    vs.append((f"A amb-goal-lateral-weight {lw} x1={x1}", d))
grid(vs, list(range(6)), sys.argv[1])

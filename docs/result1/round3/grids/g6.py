import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for lw, verge, (x0, shape) in itertools.product((1.0, 2.0, 4.0),(1.0, 1.5, 2.0),((14.0,(5.0,2.3)),(12.0,(5.0,2.3)),(12.0,(5.5,2.2)))):
    d = mk(w=2.75, verge=verge, lm=0.5, shape=shape, T=20, x0=x0, x1=65.0, opts={"order":["car_0","car_1","ambulance"],"first_prediction":"solo"})
    d["objectives"]["car"]["stay_in_lane"]["left_weight"] = lw
    vs.append((f"siren w2.75 lm0.5 lw{lw} v{verge} s{shape} x0={x0} x1=65", d))
grid(vs, list(range(6)), sys.argv[1])

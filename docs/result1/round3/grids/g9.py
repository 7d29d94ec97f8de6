import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for pad, x1, x0 in itertools.product(("straight",),(60.0,65.0,70.0),(12.0,14.0)):
    d = mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=x0, x1=x1, amb_top=14.0, opts={"order":["car_0","car_1","ambulance"],"first_prediction":"solo","padding":pad})
    vs.append((f"siren w2.75 lm0.5 v1.5 s(5,2.3) x0={x0} T20 x1={x1} {pad}", d))
grid(vs, list(range(6)), sys.argv[1])

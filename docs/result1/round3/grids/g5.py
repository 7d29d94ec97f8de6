import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for w, lm, shape, x0, x1 in itertools.product((2.75,3.0),(0.5,0.6),((5.0,2.2),(5.0,2.3),(5.5,2.2)),(10.0,12.0,14.0),(65.0,70.0,75.0)):
    vs.append((f"siren w{w} lm{lm} s{shape} x0={x0} x1={x1}", mk(w=w, verge=1.0, lm=lm, shape=shape, T=20, x0=x0, x1=x1, opts={"order":["car_0","car_1","ambulance"],"first_prediction":"solo"})))
grid(vs, list(range(6)), sys.argv[1])

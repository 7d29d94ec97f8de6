import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for w, verge, shape, x0, x1 in itertools.product((2.75,3.0),(0.6,1.0),((5.0,2.2),(5.0,2.3),(5.5,2.2)),(10.0,12.0,14.0),(50.0,55.0,60.0,65.0)):
    vs.append((f"siren w{w} v{verge} s{shape} x0={x0} x1={x1}", mk(w=w, verge=verge, shape=shape, T=20, x0=x0, x1=x1, opts={"order":["car_0","car_1","ambulance"],"first_prediction":"solo"})))
grid(vs, list(range(6)), sys.argv[1])

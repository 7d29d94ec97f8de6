import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo"}
for w, verge, x0, x1 in itertools.product((2.75,3.0),(1.5,2.0),(11.0,12.0,13.0),(65.0,)):
    vs.append((f"A w{w} v{verge} x0={x0} x1={x1}", mk(w=w, verge=verge, lm=0.5, shape=(5.0,2.3), T=20, x0=x0, x1=x1, amb_top=14.0, opts=o)))
grid(vs, list(range(10)), sys.argv[1])

import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# variant A: the ambulance's stay_on_road margin and the verge (room for the wide pass)
vs=[]
o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo"}
for rm, verge, x0 in itertools.product((0.2, 0.4, 1.0),(1.5, 2.5),(12.0, 14.0)):
    vs.append((f"A rm={rm} verge={verge} x0={x0}", mk(w=2.75, verge=verge, lm=0.5, rm=rm, shape=(5.0,2.3), T=20, x0=x0, x1=65.0, amb_top=14.0, opts=o)))
grid(vs, list(range(10)), sys.argv[1])

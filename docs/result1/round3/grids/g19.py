import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# variant A: turn length and padding
vs=[]
for T_l, x0, pad in itertools.product((3, 4, 5),(12.0, 14.0),("null","repeat")):
    o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo","padding":pad}
    vs.append((f"A T_l={T_l} x0={x0} {pad}", mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, T_l=T_l, x0=x0, x1=65.0, amb_top=14.0, opts=o)))
grid(vs, list(range(10)), sys.argv[1])

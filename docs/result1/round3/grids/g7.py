import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for order, pad, T, amb_top, x1 in itertools.product((("c0c1a",["car_0","car_1","ambulance"]),("c1c0a",["car_1","car_0","ambulance"])),("null","repeat"),(20,),(14.0,16.0),(60.0,65.0,70.0)):
    d = mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=T, x0=14.0, x1=x1, amb_top=amb_top, opts={"order":order[1],"first_prediction":"solo","padding":pad})
    vs.append((f"siren w2.75 lm0.5 v1.5 s(5,2.3) x0=14 {order[0]} {pad} T{T} at{amb_top} x1={x1}", d))
grid(vs, list(range(6)), sys.argv[1])

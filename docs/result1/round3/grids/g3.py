import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
for T in (20, 25):
  for x0 in (12.0, 18.0):
    for order in (["car_0","car_1","ambulance"],["car_0","ambulance","car_1"]):
        vs.append((f"siren w3 v0.6 s5x2.2 T{T} x0={x0} {order}", mk(w=3.0, verge=0.6, shape=(5.0,2.2), T=T, x0=x0, x1=60.0, opts={"order":order,"first_prediction":"solo"})))
grid(vs, list(range(10)), sys.argv[1])

import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# the cars keep more room (their own collision margin) than the ambulance; accurate solves; no siren
vs=[]
tight = {"fatrop":{"tol":1e-8}}
for cm, am, first, x1 in itertools.product((0.6, 1.0),(0.2,),("null","solo"),(60.0, 65.0, 70.0)):
    o = {"order":["car_0","car_1","ambulance"],"first_prediction":first,"solver_options":tight,"margins":{"car_0":cm,"car_1":cm,"ambulance":am}}
    vs.append((f"margins cars {cm} amb {am} {first} tight x1={x1}", mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=x1, amb_top=14.0, opts=o)))
grid(vs, list(range(6)), sys.argv[1])

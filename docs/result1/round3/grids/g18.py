import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# the cars keep a longer headway (collision margin along the road) than the ambulance; accurate solves
vs=[]
tight = {"fatrop":{"tol":1e-8}}
for along, first, x1 in itertools.product((1.0, 2.0, 3.0),("null","solo"),(60.0, 65.0, 70.0)):
    o = {"order":["car_0","car_1","ambulance"],"first_prediction":first,"solver_options":tight,"margins":{"car_0":[along,0.2],"car_1":[along,0.2],"ambulance":0.2}}
    vs.append((f"car headway +{along} {first} tight x1={x1}", mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=x1, amb_top=14.0, opts=o)))
grid(vs, list(range(6)), sys.argv[1])

import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# accurate solves (fatrop tol 1e-8) without the siren, and with Jacobi updates
vs=[]
base = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
tight = {"fatrop":{"tol":1e-8}}
vs.append(("A-null fatrop tol 1e-8", mk(**base, opts={"order":["car_0","car_1","ambulance"],"solver_options":tight})))
vs.append(("A-jacobi-solo fatrop tol 1e-8", mk(**base, opts={"parallel":True,"first_prediction":"solo","solver_options":tight})))
vs.append(("A-ambfirst fatrop tol 1e-8", mk(**base, opts={"order":["ambulance","car_0","car_1"],"solver_options":tight})))
grid(vs, list(range(10)), sys.argv[1])

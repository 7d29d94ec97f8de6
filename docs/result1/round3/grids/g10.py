import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
vs=[]
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo"}
vs.append(("A: siren+cars first, w2.75 v1.5 lm0.5 s(5,2.3) x0=14 x1=65 T20 top14/8.5", mk(**best, opts=o)))
vs.append(("A-null: same, first_prediction null", mk(**best, opts={"order":["car_0","car_1","ambulance"]})))
vs.append(("A-jacobi: same, Jacobi", mk(**best, opts={"parallel":True,"first_prediction":"solo"})))
vs.append(("A-ambfirst: same, order ambulance first", mk(**best, opts={"order":["ambulance","car_0","car_1"],"first_prediction":"solo"})))
vs.append(("A-goal1: same, cars reach_goal tol 1", mk(**{**best, "gt":1.0}, opts=o)))
vs.append(("A-lm0.7", mk(**{**best, "lm":0.7}, opts=o)))
vs.append(("A-x0=12", mk(**{**best, "x0":12.0}, opts=o)))
grid(vs, list(range(10)), sys.argv[1])

import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
from mk import mk
# a slower overtake (lower ambulance top speed) so that the meeting with car_1 falls inside it
vs=[]
o = {"order":["car_0","car_1","ambulance"],"first_prediction":"solo"}
for at, x0, x1 in itertools.product((12.5, 13.0, 14.0),(12.0, 14.0, 16.0),(55.0, 60.0, 65.0, 70.0)):
    vs.append((f"A at{at} x0={x0} x1={x1}", mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0,2.3), T=20, x0=x0, x1=x1, amb_top=at, opts=o)))
grid(vs, list(range(6)), sys.argv[1])

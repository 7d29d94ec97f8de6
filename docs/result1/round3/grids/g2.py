import sys, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
vs=[]
def mk(w=2.75, verge=0.5, shape=(4.5,2.0), T=20, T_l=5, amb_top=14.0, car_top=8.5, x0=15.0, x1=70.0, lm=0.7, rm=0.6, nbt=0.5, gt=250.0, opts=None):
    return {"road":{"lane_width":w,"verge":verge},"collision_radius":shape[0],"collision_width":shape[1],"planner":{"T":T,"T_l":T_l},
            "players":{"ambulance":{"max_speed":amb_top},"car_0":{"max_speed":car_top,"position":[x0,0.0]},"car_1":{"max_speed":car_top,"position":[x1,w]}},
            "objectives":{"car":{"stay_in_lane":{"margin":lm},"not_brake":{"tolerance":nbt},"reach_goal":{"tolerance":gt}},"ambulance":{"stay_on_road":{"margin":rm}}},
            "options":opts or {}}
for order in (["car_1","car_0","ambulance"],["car_1","ambulance","car_0"],["car_0","car_1","ambulance"]):
    for x1 in (60.0, 70.0, 80.0):
        for first in ("null","solo"):
            vs.append((f"{order} x1={x1} {first}", mk(x1=x1, opts={"order":order,"first_prediction":first})))
grid(vs, list(range(10)), sys.argv[1])

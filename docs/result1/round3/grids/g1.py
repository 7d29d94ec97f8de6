import sys, itertools; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
vs=[]
for w, verge in [(2.75,1.5),(3.0,1.0),(3.0,2.0),(3.25,1.5)]:
    for opts in [{"first_prediction":"solo","order":["car_0","car_1","ambulance"]},
                 {"first_prediction":"solo","order":["car_0","car_1","ambulance"],"padding":"repeat"},
                 {"order":["car_0","car_1","ambulance"],"padding":"repeat"},
                 {"first_prediction":"solo","order":["car_1","car_0","ambulance"]},
                 {"first_prediction":"solo","parallel":True},
                 {"first_prediction":"solo","parallel":True,"padding":"repeat"}]:
        ch={"road":{"lane_width":w,"verge":verge},"collision_radius":4.5,"collision_width":2.0,"planner":{"T":20,"T_l":5},
            "players":{"ambulance":{"max_speed":16.0},"car_0":{"max_speed":8.75},"car_1":{"max_speed":8.75,"position":[70.0,w]}},
            "options":opts}
        vs.append((f"w{w} v{verge} {opts}", ch))
grid(vs, list(range(10)), sys.argv[1])

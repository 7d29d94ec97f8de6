import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: variant A with a longer turn length T_l (staler predictions: more "potential collisions"),
# with or without the cars' comfort tie-break. python g28.py T_L COMFORT_CARS(0/1)
import result1_round3 as R
from mk import mk
T_l, cc = int(sys.argv[1]), sys.argv[2] == "1"
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, T_l=T_l, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(**best, opts=o, comfort="cars" if cc else "none")
R.grid([(f"r5 T_l={T_l} comfort-cars={cc}", ch)], list(range(10)), log=str(Path(__file__).resolve().parents[1] / "g28.jsonl"))

import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: a road narrower than the collision shape (lane width W < collision width + margin): an
# ambulance and a car cannot pass each other with both centred in their lanes. python g26.py W COMFORT_CARS(0/1)
import result1_round3 as R
from mk import mk
w, cc = float(sys.argv[1]), sys.argv[2] == "1"
best = dict(w=w, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(**best, opts=o, comfort="cars" if cc else "none")
R.grid([(f"r5 narrow w={w} comfort-cars={cc}", ch)], list(range(10)), log=str(Path(__file__).resolve().parents[1] / "g26.jsonl"))

import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: variant A with the cars' comfort tie-break and a longer horizon T (steps of 0.1 s), car_1 at x1.
# python g27.py T X1
import result1_round3 as R
from mk import mk
T, x1 = int(sys.argv[1]), float(sys.argv[2])
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=T, x0=14.0, x1=x1, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(**best, opts=o, comfort="cars")
R.grid([(f"r5 comfort-cars T={T} x1={x1}", ch)], list(range(10)), log=str(Path(__file__).resolve().parents[1] / "g27.jsonl"))

import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: the "merge back" geometry: car_1 starts farther (x1), so the ambulance meets it just after
# passing car_0 and must cut back in front of car_0 (a conflict car_0 and car_1 can resolve by braking
# or by leaving their lane); a longer horizon T lets the ambulance see it coming. python g24.py X1 T
import result1_round3 as R
from mk import mk
x1, T = float(sys.argv[1]), int(sys.argv[2])
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=T, x0=14.0, x1=x1, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
R.grid([(f"r5 merge-back x1={x1} T={T}", mk(**best, opts=o))], list(range(10)),
       log=str(Path(__file__).resolve().parents[1] / "g24.jsonl"))

import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: a road narrower than the collision shape (an ambulance and a car cannot pass with both
# centred in their lanes) with the comfort tie-break. python g30.py W WHO(all/amb/cars/none) FIRST_PREDICTION [S0 S1]
import result1_round3 as R
from mk import mk
w, who, fp = float(sys.argv[1]), sys.argv[2], sys.argv[3]
s0, s1 = (int(sys.argv[4]), int(sys.argv[5])) if len(sys.argv) > 5 else (0, 10)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": fp}
ch = mk(w=w, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, opts=o, comfort=who)
R.grid([(f"r5 w={w} comfort-{who} {fp} seeds {s0}-{s1 - 1}", ch)], list(range(s0, s1)), log=str(Path(__file__).resolve().parents[1] / "g30.jsonl"))

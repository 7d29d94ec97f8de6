import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: three abreast only just fit in the drivable area: lane width W < collision width + margin = C
# and a verge in [C - W, 2 (C - W)), so car_0 (dodging the siren) and car_1 (dodging the ambulance)
# are both pushed to the hard limit. python g31.py W VERGE WHO(all/amb/cars/none) FIRST_PREDICTION [S0 S1]
import result1_round3 as R
from mk import mk
w, verge, who, fp = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3], sys.argv[4]
s0, s1 = (int(sys.argv[5]), int(sys.argv[6])) if len(sys.argv) > 6 else (0, 10)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": fp}
ch = mk(w=w, verge=verge, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, opts=o, comfort=who)
R.grid([(f"r5 w={w} verge={verge} comfort-{who} {fp} seeds {s0}-{s1 - 1}", ch)], list(range(s0, s1)), log=str(Path(__file__).resolve().parents[1] / "g31.jsonl"))

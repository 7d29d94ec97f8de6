import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: variant A with the cars' comfort tie-break (a lowest "comfort" level for both cars, both
# scenarios) and the ambulance's stay_on_road margin rm. python g25.py RM FIRST_SEED END_SEED [SCENARIOS]
import result1_round3 as R
from mk import mk
rm, s0, s1 = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
scen = tuple(sys.argv[4].split(",")) if len(sys.argv) > 4 else ("highway", "city")
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, rm=rm)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(**best, opts=o, comfort="cars")
seeds = list(range(s0, s1)); label = f"r5 comfort-cars rm={rm} seeds {s0}-{s1 - 1}"
R.record(label, ch, R.run(ch, seeds, scenarios=scen),
         log=str(Path(__file__).resolve().parents[1] / "g25.jsonl") if set(scen) == {"highway", "city"} else None)

import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: g32's design (lanes 2.25 m, highway verge 0.3 m, city pedestrian pavements: verge 0, the cars'
# comfort tie-break, siren, cars first) with the ambulance's stay_on_road margin RM (keeps it out of the
# outer part of the opposite lane). python g33.py RM S0 S1 SCENARIO
import result1_round3 as R
from mk import mk
rm, s0, s1, scen = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(w=2.25, verge=0.3, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, rm=rm, opts=o, comfort="cars", pavements=True)
R.record(f"r5 N rm={rm} seeds {s0}-{s1 - 1} [{scen}]", ch, R.run(ch, list(range(s0, s1)), scenarios=(scen,)), log=str(Path(__file__).resolve().parents[1] / "g33.jsonl"))

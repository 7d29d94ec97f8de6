import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: the two designs of g37 with every rate >= 8 on seeds 0-9 (C1, C2), checked on fresh seeds.
# python g38.py DESIGN(C1/C2) S0 S1
import result1_round3 as R
from mk import mk
design, s0, s1 = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
P = {"C1": dict(w=2.2, hverge=0.25, lm=0.3, rm=1.0, x1=60.0, x0=16.0, T=18),
     "C2": dict(w=2.2, hverge=0.4, lm=0.4, rm=1.0, x1=65.0, x0=16.0, T=20)}[design]
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(w=P["w"], verge=P["hverge"], lm=P["lm"], shape=(5.0, 2.3), T=P["T"], x0=P["x0"], x1=P["x1"], amb_top=14.0, rm=P["rm"], opts=o,
        comfort="cars", bicycle=True, pavements=True)
R.grid([(f"r5 {design} " + " ".join(f"{k}={v}" for k, v in P.items()) + f" seeds {s0}-{s1 - 1}", ch)], list(range(s0, s1)),
       log=str(Path(__file__).resolve().parents[1] / "g38.jsonl"))

import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: the best physical (kinematic bicycle) design of the g35 screen, on seeds S0..S1-1.
# python g36.py S0 S1
import result1_round3 as R
from mk import mk
s0, s1 = int(sys.argv[1]), int(sys.argv[2])
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(w=2.25, verge=0.3, lm=0.3, shape=(5.0, 2.3), T=20, x0=14.0, x1=60.0, amb_top=14.0, rm=1.0, opts=o)
ch["append"] = {"car": [{"name": "comfort"}]}
ch["dynamics"] = "kinematic_bicycle"; ch["dynamics_params"] = {"accel_max": 4.0}
seeds = list(range(s0, s1)); res = R.run(ch, seeds, scenarios=("highway",))
chc = copy.deepcopy(ch); chc["road"]["verge"] = 0.0
res.update(R.run(chc, seeds, scenarios=("city",)))
label = f"r5 bicycle best-of-g35 (w 2.25, verge 0.3 / city pavements, lm 0.3, rm 1.0, x1 60, cars' comfort) seeds {s0}-{s1 - 1}"
print(R.line(label, res), flush=True)
with open(Path(__file__).resolve().parents[1] / "g36.jsonl", "a") as f:
    f.write(json.dumps({"label": label, "changes": ch, "city_changes": chc, **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}) + "\n")

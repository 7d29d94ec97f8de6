import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: design N (g32/g33) and variant A with the kinematic bicycle instead of the double integrator
# (a vehicle cannot move sideways without moving forwards). python g34.py DESIGN(N/A) WHO(cars/all/none) SCENARIO
import result1_round3 as R
from mk import mk
design, who, scen = sys.argv[1], sys.argv[2], sys.argv[3]
if design == "N":
    best = dict(w=2.25, verge={"highway": 0.3, "city": 0.0}[scen], lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
else:
    best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
C = [{"name": "comfort"}]
ch = mk(**best, opts=o); ch["append"] = {"all": {"ambulance": C, "car": C}, "amb": {"ambulance": C}, "cars": {"car": C}, "none": {}}[who]
ch["dynamics"] = "kinematic_bicycle"; ch["dynamics_params"] = {"accel_max": 4.0}
res = R.run(ch, list(range(10)), scenarios=(scen,))
label = f"r5 bicycle {design} comfort-{who} [{scen}]"
print(R.line(label, res), flush=True)
with open(Path(__file__).resolve().parents[1] / "g34.jsonl", "a") as f:
    f.write(json.dumps({"label": label, "changes": ch, **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}) + "\n")

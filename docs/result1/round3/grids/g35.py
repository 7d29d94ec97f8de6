import sys, copy, json, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random search over designs with the kinematic bicycle (no sideways sliding), seeds 0-5
# screened; the city may have pedestrian pavements (its verge 0). python g35.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
C = [{"name": "comfort"}]
log = Path(__file__).resolve().parents[1] / "g35.jsonl"
for _ in range(count):
    p = dict(w=rng.choice([2.25, 2.5, 2.75]), hverge=rng.choice([0.3, 0.6, 1.0, 1.5]), pavements=rng.choice([True, False]),
             who=rng.choice(["cars", "none", "all"]), rm=rng.choice([0.6, 1.0, 1.25]), x1=rng.choice([60.0, 65.0, 70.0, 75.0]),
             T=rng.choice([15, 20, 25]), lm=rng.choice([0.3, 0.5]))
    o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=14.0, x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o)
    ch["append"] = {"all": {"ambulance": C, "car": C}, "cars": {"car": C}, "none": {}}[p["who"]]
    ch["dynamics"] = "kinematic_bicycle"; ch["dynamics_params"] = {"accel_max": 4.0}
    seeds = list(range(6))
    res = R.run(ch, seeds, scenarios=("highway",))
    chc = copy.deepcopy(ch)
    if p["pavements"]:
        chc["road"]["verge"] = 0.0
    res.update(R.run(chc, seeds, scenarios=("city",)))
    label = "bicycle " + " ".join(f"{k}={v}" for k, v in p.items())
    row = {"label": label, "params": p, "changes": ch, "city_changes": chc,
           **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}
    print(R.line(label, res), "score", R.score(row), flush=True)
    with open(log, "a") as f:
        f.write(json.dumps(row) + "\n")

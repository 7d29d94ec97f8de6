import sys, copy, json, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design B (kinematic bicycle, g36), screened on seeds 0-9 only
# (seeds 10-29 stay fresh for the check of the best). python g37.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
log = Path(__file__).resolve().parents[1] / "g37.jsonl"
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for _ in range(count):
    p = dict(w=rng.choice([2.2, 2.25, 2.3]), hverge=rng.choice([0.25, 0.3, 0.35, 0.4]), lm=rng.choice([0.2, 0.3, 0.4]),
             rm=rng.choice([0.8, 1.0, 1.2]), x1=rng.choice([55.0, 60.0, 65.0]), x0=rng.choice([12.0, 14.0, 16.0]),
             T=rng.choice([18, 20, 22]))
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=p["x0"], x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o)
    ch["append"] = {"car": [{"name": "comfort"}]}
    ch["dynamics"] = "kinematic_bicycle"; ch["dynamics_params"] = {"accel_max": 4.0}
    seeds = list(range(10)); res = R.run(ch, seeds, scenarios=("highway",))
    chc = copy.deepcopy(ch); chc["road"]["verge"] = 0.0
    res.update(R.run(chc, seeds, scenarios=("city",)))
    label = "B-neighbour " + " ".join(f"{k}={v}" for k, v in p.items())
    row = {"label": label, "params": p, "changes": ch, "city_changes": chc,
           **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}
    print(R.line(label, res), "score", R.score(row), flush=True)
    with open(log, "a") as f:
        f.write(json.dumps(row) + "\n")

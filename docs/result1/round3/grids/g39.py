import sys, copy, json, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design C1 (g38), screened on seeds 0-19 (seeds 50-99 stay fresh for
# the check of the best). python g39.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
log = Path(__file__).resolve().parents[1] / "g39.jsonl"
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for _ in range(count):
    p = dict(w=rng.choice([2.15, 2.2, 2.25]), hverge=rng.choice([0.2, 0.25, 0.3]), lm=rng.choice([0.25, 0.3, 0.35]),
             rm=rng.choice([0.9, 1.0, 1.1]), x0=rng.choice([15.0, 16.0, 17.0]), x1=rng.choice([58.0, 60.0, 62.0]),
             T=rng.choice([17, 18, 19]))
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=p["x0"], x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o)
    ch["append"] = {"car": [{"name": "comfort"}]}
    ch["dynamics"] = "kinematic_bicycle"; ch["dynamics_params"] = {"accel_max": 4.0}
    seeds = list(range(20)); res = R.run(ch, seeds, scenarios=("highway",))
    chc = copy.deepcopy(ch); chc["road"]["verge"] = 0.0
    res.update(R.run(chc, seeds, scenarios=("city",)))
    label = "C1-neighbour " + " ".join(f"{k}={v}" for k, v in p.items())
    row = {"label": label, "params": p, "changes": ch, "city_changes": chc,
           **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}
    print(R.line(label, res), "score", R.score(row), flush=True)
    with open(log, "a") as f:
        f.write(json.dumps(row) + "\n")

import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random search over designs with the kinematic bicycle (no sideways sliding), seeds 0-5
# screened; the city may have pedestrian pavements (its verge 0). python g35.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for _ in range(count):
    p = dict(w=rng.choice([2.25, 2.5, 2.75]), hverge=rng.choice([0.3, 0.6, 1.0, 1.5]), pavements=rng.choice([True, False]),
             who=rng.choice(["cars", "none", "all"]), rm=rng.choice([0.6, 1.0, 1.25]), x1=rng.choice([60.0, 65.0, 70.0, 75.0]),
             T=rng.choice([15, 20, 25]), lm=rng.choice([0.3, 0.5]))
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=14.0, x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o,
            comfort=p["who"], bicycle=True, pavements=p["pavements"])
    row = R.grid([("bicycle " + " ".join(f"{k}={v}" for k, v in p.items()), ch)], list(range(6)),
                 log=str(Path(__file__).resolve().parents[1] / "g35.jsonl"))[0]
    print("score", R.score(row), flush=True)

import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design B (kinematic bicycle, g36), screened on seeds 0-9 only
# (seeds 10-29 stay fresh for the check of the best). python g37.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for _ in range(count):
    p = dict(w=rng.choice([2.2, 2.25, 2.3]), hverge=rng.choice([0.25, 0.3, 0.35, 0.4]), lm=rng.choice([0.2, 0.3, 0.4]),
             rm=rng.choice([0.8, 1.0, 1.2]), x1=rng.choice([55.0, 60.0, 65.0]), x0=rng.choice([12.0, 14.0, 16.0]),
             T=rng.choice([18, 20, 22]))
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=p["x0"], x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o,
            comfort="cars", bicycle=True, pavements=True)
    row = R.grid([("B-neighbour " + " ".join(f"{k}={v}" for k, v in p.items()), ch)], list(range(10)),
                 log=str(Path(__file__).resolve().parents[1] / "g37.jsonl"))[0]
    print("score", R.score(row), flush=True)

import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design C1 (g38), screened on seeds 0-19 (seeds 50-99 stay fresh for
# the check of the best). python g39.py SEED COUNT
import result1_round3 as R
from mk import mk
rng = random.Random(int(sys.argv[1])); count = int(sys.argv[2])
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for _ in range(count):
    p = dict(w=rng.choice([2.15, 2.2, 2.25]), hverge=rng.choice([0.2, 0.25, 0.3]), lm=rng.choice([0.25, 0.3, 0.35]),
             rm=rng.choice([0.9, 1.0, 1.1]), x0=rng.choice([15.0, 16.0, 17.0]), x1=rng.choice([58.0, 60.0, 62.0]),
             T=rng.choice([17, 18, 19]))
    ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=p["x0"], x1=p["x1"], amb_top=14.0, rm=p["rm"], opts=o,
            comfort="cars", bicycle=True, pavements=True)
    row = R.grid([("C1-neighbour " + " ".join(f"{k}={v}" for k, v in p.items()), ch)], list(range(20)),
                 log=str(Path(__file__).resolve().parents[1] / "g39.jsonl"))[0]
    print("score", R.score(row), flush=True)

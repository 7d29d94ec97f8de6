import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: variant A with a lowest "comfort" level (all control effort) as a tie-break of the
# numerically free lateral position; VARIANT picks one: A, comfort-all, comfort-amb, comfort-cars.
import result1_round3 as R
from mk import mk
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
variants = {"A": "none", "comfort-all": "all", "comfort-amb": "amb", "comfort-cars": "cars"}  # who gets comfort (mk.COMFORT)
name = sys.argv[1]; seeds = list(range(int(sys.argv[2]), int(sys.argv[3]))) if len(sys.argv) > 3 else list(range(10))
ch = mk(**best, opts=o, comfort=variants[name])
R.grid([(f"r5 {name} seeds {seeds[0]}-{seeds[-1]}", ch)], seeds, log=str(Path(__file__).resolve().parents[1] / "g23.jsonl"))

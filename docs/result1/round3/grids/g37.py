import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design B (kinematic bicycle, g36), screened on seeds 0-9 only
# (seeds 10-29 stay fresh for the check of the best). python g37.py SEED COUNT
from mk import neighbourhood
neighbourhood("B-neighbour", dict(w=[2.2, 2.25, 2.3], hverge=[0.25, 0.3, 0.35, 0.4], lm=[0.2, 0.3, 0.4], rm=[0.8, 1.0, 1.2],
                                  x1=[55.0, 60.0, 65.0], x0=[12.0, 14.0, 16.0], T=[18, 20, 22]),
              list(range(10)), str(Path(__file__).resolve().parents[1] / "g37.jsonl"), random.Random(int(sys.argv[1])),
              int(sys.argv[2]))

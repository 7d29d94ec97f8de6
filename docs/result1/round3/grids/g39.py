import sys, random; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: random neighbourhood of design C1 (g38), screened on seeds 0-19 (seeds 50-99 stay fresh for
# the check of the best). python g39.py SEED COUNT
from mk import neighbourhood
neighbourhood("C1-neighbour", dict(w=[2.15, 2.2, 2.25], hverge=[0.2, 0.25, 0.3], lm=[0.25, 0.3, 0.35], rm=[0.9, 1.0, 1.1],
                                   x0=[15.0, 16.0, 17.0], x1=[58.0, 60.0, 62.0], T=[17, 18, 19]),
              list(range(20)), str(Path(__file__).resolve().parents[1] / "g39.jsonl"), random.Random(int(sys.argv[1])),
              int(sys.argv[2]))

import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: the comfort tie-break without the siren (first_prediction null): who gets comfort (all / amb / cars).
import result1_round3 as R
from mk import mk
who = sys.argv[1]
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "null"}
ch = mk(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, opts=o, comfort=who)
R.grid([(f"r5 null comfort-{who}", ch)], list(range(10)), log=str(Path(__file__).resolve().parents[1] / "g29.jsonl"))

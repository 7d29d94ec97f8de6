import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 4: the highway with the ambulance's stay_on_road margin rm on three blocks of ten seeds; printed, not logged.
import result1_round3 as R
from mk import mk
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for rm in (1.1, 1.25, 1.4):
    for start in (0, 10, 20):
        hw = R.run(mk(**{**best, "rm": rm}, opts=o), list(range(start, start + 10)), scenarios=("highway",))
        print(R.line(f"rm={rm} seeds {start}-{start + 9}", hw), flush=True)

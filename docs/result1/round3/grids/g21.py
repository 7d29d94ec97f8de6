import sys, copy; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 4: variant A with the ambulance's stay_on_road margin rm, and the city with pedestrian pavements
# (verge 0: the hard limit at the road edges) or with the highway's verge; printed, not logged.
import result1_round3 as R
from mk import mk
best = dict(w=2.75, verge=1.5, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
for rm in (0.6, 1.0, 1.25, 1.5, 1.75):
    for city_verge in (1.5, 0.0):
        ch = mk(**{**best, "rm": rm}, opts=o)
        hw = R.run(ch, list(range(10)), scenarios=("highway",))
        chc = copy.deepcopy(ch); chc["road"]["verge"] = city_verge
        print(R.line(f"rm={rm} city_verge={city_verge}", {**hw, **R.run(chc, list(range(10)), scenarios=("city",))}), flush=True)

import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: g31's road (W, verge) with the comfort tie-break for everybody and the siren, the city's
# verge replaced by pedestrian pavements (CITY_VERGE, hard limit). python g32.py W VERGE CITY_VERGE S0 S1 [SCENARIOS [WHO]]
# (WHO: who gets the comfort tie-break, all (default) / amb / cars / none)
import result1_round3 as R
from mk import mk
w, verge, city_verge, s0, s1 = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
scen = tuple(sys.argv[6].split(",")) if len(sys.argv) > 6 else ("highway", "city")
who = sys.argv[7] if len(sys.argv) > 7 else "all"
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
ch = mk(w=w, verge=verge, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, opts=o, comfort=who)
ch["city"] = {"road": {"verge": city_verge}}
label = f"r5 w={w} verge={verge} city_verge={city_verge} comfort-{who} solo seeds {s0}-{s1 - 1}"
R.record(label + (f" [{','.join(scen)}]" if len(scen) < 2 else ""), ch, R.run(ch, list(range(s0, s1)), scenarios=scen),
         log=str(Path(__file__).resolve().parents[1] / "g32.jsonl"))

import sys, copy, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: g31's road (W, verge) with the comfort tie-break for everybody and the siren, the city's
# verge replaced by pedestrian pavements (CITY_VERGE, hard limit). python g32.py W VERGE CITY_VERGE S0 S1 [SCENARIOS [WHO]]
# (WHO: who gets the comfort tie-break, all (default) / amb / cars / none)
import result1_round3 as R
from mk import mk
w, verge, city_verge, s0, s1 = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
scen = tuple(sys.argv[6].split(",")) if len(sys.argv) > 6 else ("highway", "city")
who = sys.argv[7] if len(sys.argv) > 7 else "all"
best = dict(w=w, verge=verge, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
C = [{"name": "comfort"}]
ch = mk(**best, opts=o); ch["append"] = {"all": {"ambulance": C, "car": C}, "amb": {"ambulance": C}, "cars": {"car": C}, "none": {}}[who]
seeds = list(range(s0, s1)); res = {}
if "highway" in scen:
    res.update(R.run(ch, seeds, scenarios=("highway",)))
if "city" in scen:
    chc = copy.deepcopy(ch); chc["road"]["verge"] = city_verge
    res.update(R.run(chc, seeds, scenarios=("city",)))
label = f"r5 w={w} verge={verge} city_verge={city_verge} comfort-{who} solo seeds {s0}-{s1 - 1}"
print(R.line(label, res), flush=True)
with open(Path(__file__).resolve().parents[1] / "g32.jsonl", "a") as f:
    f.write(json.dumps({"label": label + (f" [{','.join(scen)}]" if len(scen) < 2 else ""), "changes": ch, "city_verge": city_verge,
                        **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}) + "\n")

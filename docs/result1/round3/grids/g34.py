import sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 5: design N (g32/g33) and variant A with the kinematic bicycle instead of the double integrator
# (a vehicle cannot move sideways without moving forwards). python g34.py DESIGN(N/A) WHO(cars/all/none) SCENARIO
import result1_round3 as R
from mk import mk
design, who, scen = sys.argv[1], sys.argv[2], sys.argv[3]
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
road = dict(w=2.25, verge=0.3, pavements=True) if design == "N" else dict(w=2.75, verge=1.5)
ch = mk(**road, lm=0.5, shape=(5.0, 2.3), T=20, x0=14.0, x1=65.0, amb_top=14.0, opts=o, comfort=who, bicycle=True)
R.record(f"r5 bicycle {design} comfort-{who} [{scen}]", ch, R.run(ch, list(range(10)), scenarios=(scen,)), log=str(Path(__file__).resolve().parents[1] / "g34.jsonl"))

import os, sys; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
# Round 6: design C1 with one change at a time, aimed at its two failures (timing, sides), on
# seeds 0-49 at once. python g40.py VARIANT [VARIANT ...]
import result1_round3 as R
from mk import mk
C1 = dict(w=2.2, verge=0.25, lm=0.3, rm=1.0, x0=16.0, x1=60.0, T=18, shape=(5.0, 2.3), amb_top=14.0)
o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
V = {"C1": {}, "Tl3": dict(T_l=3), "Tl4": dict(T_l=4), "len6": dict(shape=(6.0, 2.3)), "len6x1": dict(shape=(6.0, 2.3), x0=18.0, x1=64.0),
     "ambv14": dict(amb_v=14.0), "ambtop16": dict(amb_top=16.0), "cartop8": dict(car_top=8.0),
     "len7": dict(shape=(7.0, 2.3), x0=20.0, x1=66.0), "ambv13": dict(amb_v=13.0),
     "gt1": dict(gt=1.0), "gt1none": dict(gt=1.0, comfort="none"), "none": dict(comfort="none"),
     "len7s": dict(shape=(7.0, 2.3)), "len65": dict(shape=(6.5, 2.3)), "len55": dict(shape=(5.5, 2.3)),
     "len6gt1": dict(shape=(6.0, 2.3), gt=1.0), "len6x0": dict(shape=(6.0, 2.3), x0=18.0),
     "len6x1b": dict(shape=(6.0, 2.3), x1=62.0), "len6x1c": dict(shape=(6.0, 2.3), x1=58.0),
     "len6g90": dict(shape=(6.0, 2.3), goal=90.0), "len6g100": dict(shape=(6.0, 2.3), goal=100.0),
     "len6tg150": dict(shape=(6.0, 2.3), T_g=150)}
for name in sys.argv[1:]:
    p = {**C1, "comfort": "cars", **V[name]}
    goal, T_g = p.pop("goal", None), p.pop("T_g", None)
    ch = mk(**p, opts=o, bicycle=True, pavements=True)
    if goal is not None:  # the ambulance's goal x [m] (200 in C1)
        ch["players"]["ambulance"]["goal"] = [goal, 0.0]
    if T_g is not None:  # the game's length [steps] (80 in C1)
        ch["T_g"] = T_g
    seeds = [int(a) for a in os.environ.get("SEEDS", "0-49").split("-")]
    R.grid([(f"r6 C1+{name} seeds {seeds[0]}-{seeds[1]}", ch)], list(range(seeds[0], seeds[1] + 1)), log=str(Path(__file__).resolve().parents[1] / "g40.jsonl"))

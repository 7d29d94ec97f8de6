_C = [{"name": "comfort"}]
# who gets the comfort tie-break (a lowest "comfort" level): the append changes of each choice
COMFORT = {"all": {"ambulance": _C, "car": _C}, "amb": {"ambulance": _C}, "cars": {"car": _C}, "none": {}}


def mk(w=2.75, verge=0.5, shape=(4.5,2.0), T=20, T_l=5, amb_top=14.0, car_top=8.5, x0=15.0, x1=70.0, lm=0.7, rm=0.6, nbt=0.5, gt=250.0, opts=None, amb_v=12.0, car_v=8.0, pert=None,
       append=None, comfort=None, bicycle=False, pavements=False):
    """A variant of scripts/result1_round3.py; append: new lowest levels by role or name; comfort: who
    gets the comfort tie-break (a key of COMFORT, instead of append); bicycle: the
    kinematic bicycle (accel_max 4) instead of the double integrator; pavements: the city's verge 0."""
    d = {"road":{"lane_width":w,"verge":verge},"collision_radius":shape[0],"collision_width":shape[1],"planner":{"T":T,"T_l":T_l},
            "players":{"ambulance":{"max_speed":amb_top,"velocity":[amb_v,0.0]},"car_0":{"max_speed":car_top,"position":[x0,0.0],"velocity":[car_v,0.0]},"car_1":{"max_speed":car_top,"position":[x1,w],"velocity":[-car_v,0.0]}},
            "objectives":{"car":{"stay_in_lane":{"margin":lm},"not_brake":{"tolerance":nbt},"reach_goal":{"tolerance":gt}},"ambulance":{"stay_on_road":{"margin":rm}}},
            "options":opts or {}}
    if pert: d["perturbation"] = pert
    if comfort is not None: append = COMFORT[comfort]
    if append: d["append"] = append
    if bicycle: d["dynamics"], d["dynamics_params"] = "kinematic_bicycle", {"accel_max": 4.0}
    if pavements: d["city"] = {"road": {"verge": 0.0}}
    return d


def neighbourhood(label, choices, seeds, log, rng, count):
    """A random neighbourhood search of the bicycle designs of round 5 (g37, g39): ``count`` designs,
    each parameter drawn by ``rng.choice`` from ``choices`` (a dict of w, hverge, lm, rm, x0, x1, T
    in the order they are drawn), played on ``seeds`` with the siren, cars first, the cars' comfort and the city's
    pavements; rows appended to ``log``, the score printed."""
    import result1_round3 as R

    o = {"order": ["car_0", "car_1", "ambulance"], "first_prediction": "solo"}
    for _ in range(count):
        p = {k: rng.choice(v) for k, v in choices.items()}
        ch = mk(w=p["w"], verge=p["hverge"], lm=p["lm"], shape=(5.0, 2.3), T=p["T"], x0=p["x0"], x1=p["x1"], amb_top=14.0,
                rm=p["rm"], opts=o, comfort="cars", bicycle=True, pavements=True)
        row = R.grid([(f"{label} " + " ".join(f"{k}={v}" for k, v in p.items()), ch)], seeds, log=log)[0]
        print("score", R.score(row), flush=True)

def mk(w=2.75, verge=0.5, shape=(4.5,2.0), T=20, T_l=5, amb_top=14.0, car_top=8.5, x0=15.0, x1=70.0, lm=0.7, rm=0.6, nbt=0.5, gt=250.0, opts=None, amb_v=12.0, car_v=8.0, pert=None):
    d = {"road":{"lane_width":w,"verge":verge},"collision_radius":shape[0],"collision_width":shape[1],"planner":{"T":T,"T_l":T_l},
            "players":{"ambulance":{"max_speed":amb_top,"velocity":[amb_v,0.0]},"car_0":{"max_speed":car_top,"position":[x0,0.0],"velocity":[car_v,0.0]},"car_1":{"max_speed":car_top,"position":[x1,w],"velocity":[-car_v,0.0]}},
            "objectives":{"car":{"stay_in_lane":{"margin":lm},"not_brake":{"tolerance":nbt},"reach_goal":{"tolerance":gt}},"ambulance":{"stay_on_road":{"margin":rm}}},
            "options":opts or {}}
    if pert: d["perturbation"] = pert
    return d

"""The names a planner's settings choose from, in one light module (no CasADi, no numpy) that
the low-level NLP builder, both planners and the CLI import.

- :data:`SOLVERS`: the NLP solvers (CasADi ``nlpsol`` plugins) a planner's problems can use;
- :data:`PADDINGS`: the ways a shifted plan is padded back to the horizon;
- :data:`WARM_STARTS`, :data:`SLACKS`: how the coupled baseline starts its rounds and writes its
  levels' objectives (:mod:`agents.baseline`).
"""

__all__ = ["SOLVERS", "PADDINGS", "WARM_STARTS", "SLACKS"]

SOLVERS = ("fatrop", "ipopt", "sqp")  # CasADi nlpsol plugins (sqp = sqpmethod)
PADDINGS = ("null", "repeat")  # pad a shifted plan with the null action or its last action
WARM_STARTS = ("shifted", "zeros")  # the baseline's: from the last point, or from zero multipliers (the reference)
SLACKS = ("squared", "linear")  # the baseline's level objectives: IBR's squared slacks, or the reference's linear

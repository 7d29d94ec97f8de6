"""The names a planner's settings choose from, in one light module (no CasADi, no numpy) that
the low-level NLP builder, both planners and the CLI import.

- :data:`SOLVERS`: the NLP solvers (CasADi ``nlpsol`` plugins) a planner's problems can use;
- :data:`PADDINGS`: the ways a shifted plan is padded back to the horizon;
- :data:`FORMULATIONS`: the complementarity formulations of the coupled baseline
  (:mod:`agents.baseline.kkt`).
"""

__all__ = ["SOLVERS", "PADDINGS", "FORMULATIONS"]

SOLVERS = ("fatrop", "ipopt", "sqp")  # CasADi nlpsol plugins (sqp = sqpmethod)
PADDINGS = ("null", "repeat")  # pad a shifted plan with the null action or its last action
FORMULATIONS = ("summed", "pairwise", "penalty", "ks", "fb")

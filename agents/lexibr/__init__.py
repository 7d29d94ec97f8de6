"""The lexicographic IBR-over-time planner (the paper's Algorithms 1 and 2) in CasADi.

- :mod:`agents.lexibr.problem`: one parametric NLP per (player, level), built once;
- :mod:`agents.lexibr.best_response`: a player's lexicographic best response;
- :mod:`agents.lexibr.ibr`: IBR over time with shift-and-pad predictions;
- :mod:`agents.lexibr.planner`: the receding-horizon planner and its policies (kind ``lexibr``).

``LexIBRPlanner.stats()["stages"]``: one entry per decision stage with ``step``, ``time`` (wall,
around the whole stage) and ``cpu_time`` [s], ``iterations``, ``converged``, ``change`` and
``l1_next`` (see :mod:`agents.lexibr.ibr`), per controlled agent ``level_times`` (solver wall time
per level, summed over iterations [s]), ``status`` (per level: the solver's status,
``"skipped"``, ``"failed: ..."``), ``values`` (per-level violations of the plan), ``skipped``
(levels skipped, counted over iterations), and ``fallbacks`` (``"agent: what it executed"``).
"""

from agents.lexibr.best_response import BestResponse, LexicographicBestResponse
from agents.lexibr.ibr import IBRResult, LexIBR
from agents.lexibr.planner import LexIBRPlanner, PlannerConfig, make_lexibr
from agents.lexibr.problem import LevelProblem
from agents.options import PADDINGS, SOLVERS
from agents.pieces import player_pieces
from agents.receding import shift_and_pad

__all__ = [
    "BestResponse", "IBRResult", "LevelProblem", "LexIBR", "LexIBRPlanner",
    "LexicographicBestResponse", "PADDINGS", "PlannerConfig", "SOLVERS", "make_lexibr", "player_pieces",
    "shift_and_pad",
]

"""The coupled GOOP baseline: every player's nested lexicographic problem flattened with KKT
conditions, all players stacked into one mixed complementarity problem (outer level exact, inner
levels relaxed), solved by semismooth Newton over the reference's relaxation schedule, in receding
horizon (policy kind ``baseline``).

- :mod:`agents.baseline.kkt`: the symbolic flattening and the coupled MCP (CasADi);
- :mod:`agents.baseline.mcp`: the semismooth Newton MCP solver (numpy and scipy);
- :mod:`agents.baseline.planner`: the receding-horizon agent and its policies.
"""

from agents.baseline.planner import BaselineConfig, BaselinePlanner, make_baseline

__all__ = ["BaselineConfig", "BaselinePlanner", "make_baseline", "CoupledGame", "flatten_player"]


def __getattr__(name: str):  # the CasADi part on first use
    if name in ("CoupledGame", "flatten_player", "FlatPlayer", "GameSolution", "Residuals"):
        from agents.baseline import kkt

        return getattr(kkt, name)
    raise AttributeError(name)

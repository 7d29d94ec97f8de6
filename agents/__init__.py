"""Everything that chooses actions: the Policy protocol, scripted drivers, the lexicographic
IBR-over-time planner (``agents.lexibr``), the coupled baseline (``agents.baseline``) and
Stable-Baselines3 policies (``agents.learned``)."""

from agents.base import POLICY_KINDS, Policy, make_policies, others_from, parse_assignments, register_kind

__all__ = ["Policy", "POLICY_KINDS", "make_policies", "others_from", "parse_assignments", "register_kind"]

"""``goop scenarios``: the built-in scenarios as a table, or one of them as TOML.

Examples::

    goop scenarios                                  # road, players, preference orders, dt, T_g, planner defaults
    goop scenarios --show highway > highway.toml    # edit, then: goop rollout --scenario-file highway.toml
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "run", "scenario_table"]

EXAMPLES = """examples:
  goop scenarios
  goop scenarios --show highway > my_highway.toml
  goop rollout --scenario-file my_highway.toml --policy all=scripted:yield
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "scenarios",
        help="list the built-in scenarios, or print one as TOML (--show NAME)",
        description="List the built-in scenarios (road, players, preference orders highest first, dt, game "
        "length T_g, planner defaults T and T_l), or print one as a TOML file that --scenario-file accepts.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--show", metavar="NAME", help="print scenario NAME as TOML (to stdout)")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from goop_env.scenarios import SCENARIOS, get_scenario

    if args.show is not None:
        print(get_scenario(args.show).to_toml(), end="")
        return 0
    print(scenario_table(SCENARIOS.values()))
    return 0


def scenario_table(scenarios: Any) -> str:
    """A text table of ``scenarios`` (an iterable of :class:`~goop_env.scenarios.Scenario`)."""
    from goop.commands.common import format_table

    rows = []
    for s in scenarios:
        road = f"{s.road.layout}\n{s.road.length:g} m x {s.road.n_lanes} lanes\nof {s.road.lane_width:g} m"
        players = "\n".join(f"{p.name} ({p.role})" for p in s.players)
        orders = "\n".join(" > ".join(p.preference.names) for p in s.players)
        rows.append([s.name, road, players, orders, f"{s.dt:g}", f"{s.T_g}", f"{s.planner.T} / {s.planner.T_l}"
                     + ("" if s.planner.T_mixed is None else f"\n(T {s.planner.T_mixed} mixed)"),
                     f"{s.collision_radius:g}"])
    table = format_table(
        ["scenario", "road", "players", "preference order (highest first)", "dt [s]", "T_g [steps]",
         "planner T / T_l [steps]", "collision radius [m]"],
        _spaced(rows),
    )
    return table + "\n\nshow one as TOML: goop scenarios --show NAME"


def _spaced(rows: list[list[str]]) -> list[list[str]]:
    """Rows with an empty line between scenarios (multi-line cells read better)."""
    out: list[list[str]] = []
    for k, row in enumerate(rows):
        if k:
            out.append([""] * len(row))
        out.append(row)
    return out

"""Figures of a goop episode, after the paper's scenario figures (matplotlib, Agg backend).

:func:`trajectory_figure` draws a :class:`~goop_env.rollout.RolloutRecord`:

- top: the road (lanes, markings, road edges, the verges and the hard limit of the drivable
  area) with each vehicle's executed path (solid, a dot
  every second, a square at its final position), the predictions the policies made along the
  way (dashed, from ``record.overlays``, one per decision stage), the goals (x), collisions
  (star), and each vehicle's preference order in the legend (highest priority first). The
  lateral axis is stretched and points down, as in the videos;
- bottom: speed [m/s], lateral offset from the own lane's centre [m] and the pairwise distances
  (with more than ``MAX_PAIRWISE`` vehicles, each vehicle's distance to its nearest other)
  [m] with the collision radius, over time [s]; with an elliptical collision shape (a
  ``collision_width``) the distance is measured in the ellipse's metric,
  ``radius * sqrt((dx / radius)^2 + (dy / width)^2)``, so that the vehicles touch where it
  crosses the radius.

:func:`learning_curve_figure` draws ``goop train``'s evaluations against the learner steps
(mean return; goal, collision and off-road rates; the final held-out evaluation marked apart).

:func:`comparison_figure` stacks the road panels of several records (``goop rollout --compare
highway,city``: the paper's Result 1 at a glance). :func:`evaluation_figure` draws ``goop
evaluate``'s table as bar charts per team. :func:`save_trajectory_figure` and
:func:`save_figure` write atomically (PNG, or PDF / SVG by the suffix).
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from goop_env.files import atomic_output, check_suffix
from goop_env.preferences import colliding

__all__ = ["FIGURE_SUFFIXES", "trajectory_figure", "comparison_figure", "evaluation_figure", "leaderboard_figure",
           "draw_road_panel", "save_figure", "save_trajectory_figure", "learning_curve_figure"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
MAX_PREDICTION_STAGES = 20  # predictions drawn per agent (evenly spread over the episode)
MAX_PAIRWISE = 4  # up to this many vehicles every pair's distance is drawn; beyond, each one's nearest other
_TEAM_COLORS = ("#4c72b0", "#55a868", "#c44e52", "#8172b2", "#ccb974", "#64b5cd", "#8c8c8c")


def trajectory_figure(record: Any):
    """The figure of ``record`` (a ``RolloutRecord``), a ``matplotlib.figure.Figure``: the road
    panel (:func:`draw_road_panel`) above speed, lateral offset and pairwise distances."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    from goop_env.scenarios import scenario_from_dict

    scenario = scenario_from_dict(record.scenario)
    road, model = scenario.make_road(), scenario.make_model()
    agents = list(record.agents)
    colors = _colors(scenario)
    states = record.states_array  # (steps + 1, N, n)
    times = np.arange(len(states)) * float(record.dt)

    fig = Figure(figsize=(13, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, 3, height_ratios=[1.15, 1.0])
    ax_road = fig.add_subplot(grid[0, :])
    ax_speed, ax_lat, ax_dist = (fig.add_subplot(grid[1, j]) for j in range(3))
    draw_road_panel(ax_road, record)

    for i, agent in enumerate(agents):
        speed = [float(np.hypot(*model.velocity(x))) for x in states[:, i]]
        lane = scenario.player(agent).lane
        lateral = [float(road.lateral_offset(x[0], x[1], lane)) for x in states[:, i]]
        ax_speed.plot(times, speed, color=colors[agent], label=agent)
        ax_lat.plot(times, lateral, color=colors[agent], label=agent)
    d_min = np.inf
    radius, width = scenario.collision_radius, scenario.collision_width or scenario.collision_radius
    stretch = np.array([1.0, radius / width])  # the collision ellipse's metric (1, 1 for a disc)
    if len(agents) <= MAX_PAIRWISE:
        for i, j in itertools.combinations(range(len(agents)), 2):
            d = np.linalg.norm((states[:, i, :2] - states[:, j, :2]) * stretch, axis=1)
            d_min = min(d_min, float(d.min()))
            ax_dist.plot(times, d, color=colors[agents[i]], ls=(0, (6, 2)), label=f"{agents[i]} - {agents[j]}")
            ax_dist.plot(times, d, color=colors[agents[j]], ls=(6, (6, 2)))
        dist_label = "pairwise distance [m]"
    else:  # traffic: N (N - 1) / 2 pairs would be unreadable; each vehicle's nearest other
        gaps = np.linalg.norm((states[:, :, None, :2] - states[:, None, :, :2]) * stretch, axis=-1)
        gaps[:, np.arange(len(agents)), np.arange(len(agents))] = np.inf
        for i, agent in enumerate(agents):
            d = gaps[:, i].min(axis=1)
            d_min = min(d_min, float(d.min()))
            ax_dist.plot(times, d, color=colors[agent], label=agent)
        dist_label = "distance to the nearest other [m]"
    if width != radius:
        dist_label += f"\n(metric of the {radius:g} x {width:g} m collision ellipse)"
    ax_dist.axhline(scenario.collision_radius, color="r", ls=":", lw=1.5, label=f"collision radius {scenario.collision_radius:g} m")
    ax_dist.set_yscale("log")
    ax_dist.set_ylim(bottom=max(min(0.5 * scenario.collision_radius, 0.8 * d_min), 1e-2))
    ax_dist.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax_dist.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax_dist.yaxis.set_minor_formatter(NullFormatter())
    for ax, ylabel in ((ax_speed, "speed [m/s]"), (ax_lat, "lateral offset from own lane centre [m]"),
                       (ax_dist, dist_label)):
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def comparison_figure(records: Sequence[Any]):
    """The road panels of several records stacked, one per record (e.g. ``highway`` above
    ``city``: the same road and initial states, different preference orders), as the paper
    shows them; a ``matplotlib.figure.Figure``."""
    from matplotlib.figure import Figure

    if not records:
        raise ValueError("a comparison figure needs at least one record")
    fig = Figure(figsize=(13, 3.6 * len(records)), layout="constrained")
    for ax, record in zip(fig.subplots(len(records), 1, squeeze=False)[:, 0], records):
        draw_road_panel(ax, record)
    return fig


def evaluation_figure(table: Sequence[dict[str, Any]], scenario: Any, title: str | None = None):
    """``goop evaluate``'s summary (the rows of :func:`goop.evaluation.summarize`) as bar charts,
    one bar per team: the ambulance's goal rate, the collision rate and the decision time [ms]
    (mean per step, the maximum as a black tick), then per agent its mean per-level violations
    (summed over an episode; grouped by level, symmetric-log axis since the levels' units differ,
    e.g. m² of distance against m² of leaving the lane). A ``matplotlib.figure.Figure``."""
    from matplotlib.figure import Figure

    if not table:
        raise ValueError("an evaluation figure needs at least one team")
    teams = [str(e["team"]) for e in table]
    colors = [_TEAM_COLORS[k % len(_TEAM_COLORS)] for k in range(len(teams))]
    agents = [p.name for p in scenario.players]
    columns = 3
    rows = 1 + -(-len(agents) // columns)
    fig = Figure(figsize=(4.6 * columns, 3.3 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    x = np.arange(len(teams))
    rates = [("ambulance_goal_rate", "ambulance goal rate"), ("collision_rate", "collision rate")]
    for ax, (key, label) in zip(axes[0], rates):
        values = [float(e.get(key, np.nan)) for e in table]
        ax.bar(x, np.nan_to_num(values), color=colors)
        for k, v in enumerate(values):
            ax.text(k, (0.0 if np.isnan(v) else v) + 0.02, "–" if np.isnan(v) else f"{v:.2f}", ha="center", fontsize=8)
        ax.set_ylim(0.0, 1.1)
        ax.set_title(label)
    ax = axes[0][2]
    ax.bar(x, [float(e["decide_ms_mean"]) for e in table], color=colors)
    ax.plot(x, [float(e["decide_ms_max"]) for e in table], "_", color="k", ms=18, mew=2, label="max over steps")
    ax.set_yscale("log")
    ax.set_title("decision time per step [ms] (mean)")
    ax.legend(fontsize=8)
    for ax in axes[0]:
        ax.set_xticks(x, teams, rotation=30, ha="right", fontsize=8)
    width = 0.8 / len(teams)
    for k, agent in enumerate(agents):
        ax = axes[1 + k // columns][k % columns]
        levels = list(scenario.player(agent).preference.names)
        for j, team in enumerate(table):
            values = [float(team[f"{agent}_L{i}_{name}"]) for i, name in enumerate(levels, 1)]
            ax.bar(np.arange(len(levels)) + (j - (len(teams) - 1) / 2) * width, values, width, color=colors[j],
                   label=teams[j])
        ax.set_yscale("symlog", linthresh=1e-2)
        top = max(float(team[f"{agent}_L{i}_{name}"]) for team in table for i, name in enumerate(levels, 1))
        ax.set_ylim(0.0, max(1.0, 3.0 * top))  # below 1e-2 the axis is linear: tiny violations stay visible as such
        if top == 0.0:
            ax.text(0.5, 0.5, "no violations", transform=ax.transAxes, ha="center", color="0.4")
        ax.set_xticks(np.arange(len(levels)), [f"L{i} {name}" for i, name in enumerate(levels, 1)], fontsize=8)
        ax.set_title(f"{agent}: violations per episode (mean)")
        ax.grid(axis="y", alpha=0.3)
    axes[1][0].legend(fontsize=7)
    for k in range(len(agents), (rows - 1) * columns):
        axes[1 + k // columns][k % columns].set_visible(False)
    fig.suptitle(title or f"{scenario.name}: {int(table[0]['episodes'])} episodes per team")
    return fig


def draw_road_panel(ax: Any, record: Any) -> None:
    """Draw the road of ``record`` on ``ax``: the drivable area's hard limits (dotted), the road
    edges (solid) and lane lines (dashed white), every vehicle's executed path (solid, a dot
    every second, a square at the end), the predictions the policies made (dashed, one per
    decision stage), the goals (x), the first collision (star), and each vehicle's preference
    order in the legend. The lateral axis points down, as in the videos."""
    from goop_env.scenarios import scenario_from_dict

    scenario = scenario_from_dict(record.scenario)
    road = scenario.make_road()
    colors = _colors(scenario)
    states = record.states_array
    _draw_road(ax, road)
    _draw_predictions(ax, record, colors)
    every_second = max(1, round(1.0 / float(record.dt)))
    for i, agent in enumerate(record.agents):
        xy = states[:, i, :2]
        order = " > ".join(record.preferences.get(agent, []))
        label = f"{agent} ({record.policies.get(agent, '?')}):\n  {order}"
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[agent], lw=2.2, label=label)
        ax.plot(xy[::every_second, 0], xy[::every_second, 1], "o", color=colors[agent], ms=3)
        ax.plot(*xy[-1], "s", color=colors[agent], ms=8, mec="k")
        ax.plot(*scenario.player(agent).goal, "x", color=colors[agent], ms=10, mew=2.5)
    _mark_collisions(ax, states, scenario.collision_radius, scenario.collision_width)
    xs = states[:, :, 0]
    x_lo, x_hi = float(xs.min()) - 10.0, float(xs.max()) + 10.0
    ax.set_xlim(max(x_lo, -5.0), min(x_hi, road.length + 5.0))
    ys = states[:, :, 1]
    y_lo = min(road.limit_low - road.pavement - 0.5, float(ys.min()) - 1.0)
    y_hi = max(road.limit_high + road.pavement + 0.5, float(ys.max()) + 1.0)
    ax.set_ylim(y_hi, y_lo)  # y down, as in the videos
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    crashes = [a for a in record.agents if record.collision.get(a) or (record.off_limits or {}).get(a)]
    outcome = f"crash: {', '.join(crashes)}" if crashes else "no collision"
    ax.set_title(
        f"{scenario.name}: seed {record.seed}, {record.steps} steps ({record.steps * float(record.dt):.1f} s), {outcome}"
        " -- executed paths solid (dot every 1 s), predictions dashed"
    )
    ax.plot([], [], "--", color="0.3", lw=1.0, label="predictions (per decision stage)")
    ax.plot([], [], "x", color="0.3", ms=8, mew=2, label="goal")
    ax.plot([], [], ":", color="0.1", lw=1.5, label="hard limit (road + verge)")
    if road.pavement > 0:  # a legend entry after the agents' (the bands are drawn first, under everything)
        ax.fill([], [], **_PAVEMENT, label="pavement (pedestrians)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, borderaxespad=0.0,
              title="agent (policy):\npreferences, highest first", title_fontsize=8)


def learning_curve_figure(evaluations: Sequence[dict[str, Any]], title: str = ""):
    """``goop train``'s learning curve: per evaluation (dicts with ``timesteps``,
    ``mean_return``, ``goal_rate``, ``collision_rate``, ``off_road_rate``, optional ``final``),
    the mean environment return (top) and the rates (bottom) against the learner steps; the
    periodic evaluations as lines, the final held-out one as separate markers."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0), constrained_layout=True)
    ax_return, ax_rates = fig.subplots(2, 1, sharex=True)
    periodic = [e for e in evaluations if not e.get("final")]
    final = [e for e in evaluations if e.get("final")]
    success = "success_rate" if all("success_rate" in e for e in evaluations) else "goal_rate"  # (older histories)
    rates = ((success, success.split("_")[0], "tab:green"), ("collision_rate", "collision", "tab:red"),
             ("off_road_rate", "off road", "tab:orange"))
    steps = [e["timesteps"] for e in periodic]
    ax_return.plot(steps, [e["mean_return"] for e in periodic], "o-", color="tab:blue", ms=3, label="validation")
    for key, label, color in rates:
        ax_rates.plot(steps, [e[key] for e in periodic], "o-", color=color, ms=3, label=label)
    for e in final:
        ax_return.plot([e["timesteps"]], [e["mean_return"]], "*", color="tab:blue", ms=11,
                       label=f"final, held-out ({e.get('episodes', '?')} episodes)")
        for key, label, color in rates:
            ax_rates.plot([e["timesteps"]], [e[key]], "*", color=color, ms=11)
    ax_return.set_ylabel("mean return (env reward)")
    ax_rates.set_ylabel("rate over episodes")
    ax_rates.set_ylim(-0.03, 1.03)
    ax_rates.set_xlabel("learner steps")
    ax_return.legend(fontsize=8)
    ax_rates.legend(fontsize=8, title="lines: validation; stars: final held-out", title_fontsize=8)
    for ax in (ax_return, ax_rates):
        ax.grid(alpha=0.3)
    if title:
        ax_return.set_title(title, fontsize=10)
    return fig


def leaderboard_figure(scores: dict[str, Sequence[dict[str, Any]]]):
    """The leaderboard (:func:`goop.leaderboard.run_leaderboard`'s scores): one row of panels per
    task, crash rate, ambulance success rate and progress, one bar per entry with its 95 %
    interval. A ``matplotlib.figure.Figure``."""
    from matplotlib.figure import Figure

    if not scores:
        raise ValueError("a leaderboard figure needs at least one task")
    columns = (("crash_rate", "crash rate"), ("success_rate", "ambulance success"), ("progress", "ambulance progress"))
    fig = Figure(figsize=(12.0, 2.6 * len(scores)), layout="constrained")
    axes = fig.subplots(len(scores), len(columns), squeeze=False)
    for row, (task, entries) in zip(axes, scores.items()):
        names = [str(e["entry"]) for e in entries]
        x = np.arange(len(names))
        colors = [_TEAM_COLORS[k % len(_TEAM_COLORS)] for k in range(len(names))]
        for ax, (key, label) in zip(row, columns):
            value = np.array([e[key].value for e in entries], dtype=float)
            low = np.array([e[key].low for e in entries], dtype=float)
            high = np.array([e[key].high for e in entries], dtype=float)
            ax.bar(x, np.nan_to_num(value), color=colors)
            ax.errorbar(x, np.nan_to_num(value), yerr=[np.nan_to_num(value - low), np.nan_to_num(high - value)],
                        fmt="none", ecolor="k", capsize=3, lw=1)
            ax.set_ylim(0.0, 1.05)
            ax.set_title(f"{task}: {label}", fontsize=9)
            ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
            ax.grid(axis="y", alpha=0.3)
    return fig


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Save ``fig`` to ``path`` atomically (format by suffix: PNG, PDF, SVG)."""
    suffix = check_suffix(path, "figure", FIGURE_SUFFIXES)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=suffix[1:], dpi=dpi)
    return Path(path)


def save_trajectory_figure(record: Any, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Draw ``record`` (:func:`trajectory_figure`) and save it to ``path`` atomically."""
    check_suffix(path, "figure", FIGURE_SUFFIXES)
    return save_figure(trajectory_figure(record), path, dpi)


def _colors(scenario: Any) -> dict[str, tuple[float, ...]]:
    from goop_env.rendering import agent_colors

    return {a: tuple(c / 255 for c in rgb) for a, rgb in agent_colors(scenario).items()}


_PAVEMENT = {"facecolor": (0.75, 0.71, 0.65), "edgecolor": "0.45", "hatch": ".."}  # a pedestrian pavement


def _draw_road(ax: Any, road: Any) -> None:
    from matplotlib.patches import Rectangle

    ax.set_facecolor((0.55, 0.47, 0.40))  # beyond the hard limit
    ax.add_patch(Rectangle((0.0, road.limit_low), road.length, road.limit_high - road.limit_low,
                           color=(0.80, 0.87, 0.78), zorder=0))  # the verges: drivable, off road
    if road.pavement > 0:  # pedestrian pavements beyond the hard limit (hatched)
        for y0 in (road.limit_low - road.pavement, road.limit_high):
            ax.add_patch(Rectangle((0.0, y0), road.length, road.pavement, **_PAVEMENT, lw=0.0, zorder=0))
    for y in road.lateral_limits():
        ax.plot([0.0, road.length], [y, y], ":", color="0.1", lw=1.5, zorder=1)
    for k, lane in enumerate(road.lanes):
        centre, width = float(road.centres_y[k]), float(road.widths[k])
        ax.add_patch(Rectangle((0.0, centre - width / 2), road.length, width, color="0.72", zorder=0))
        arrow = "\u2192" if road.directions[k] > 0 else "\u2190"
        ax.text(2.0, centre, f"lane {k} {arrow}", fontsize=7, va="center", color="0.3", zorder=1)
    for y in (road.y_min, road.y_max):
        ax.plot([0.0, road.length], [y, y], "-", color="0.25", lw=1.5, zorder=1)
    for y in sorted(set(np.round(road.centres_y[:-1] + road.widths[:-1] / 2, 6)) - {round(road.y_max, 6)}):
        ax.plot([0.0, road.length], [y, y], "--", color="white", lw=1.5, zorder=1)


def _draw_predictions(ax: Any, record: Any, colors: dict[str, tuple[float, ...]]) -> None:
    """Dashed predictions, one per decision stage (a stage = the overlays changed)."""
    for agent in record.agents:
        stages, last = [], None
        for overlay in record.overlays:
            path = (overlay or {}).get("predictions", {}).get(agent)
            if path and path != last:
                stages.append(np.asarray(path, dtype=float).reshape(-1, 2))
            last = path
        if len(stages) > MAX_PREDICTION_STAGES:
            keep = np.linspace(0, len(stages) - 1, MAX_PREDICTION_STAGES).round().astype(int)
            stages = [stages[k] for k in keep]
        for path in stages:
            ax.plot(path[:, 0], path[:, 1], "--", color=colors[agent], lw=1.0, alpha=0.6)


def _mark_collisions(ax: Any, states: np.ndarray, radius: float, width: float | None) -> None:
    """A star at the first step with a collision (the environment's test), between the vehicles
    in it."""
    for positions in states[:, :, :2]:
        hit = colliding(positions, radius, width)
        if any(hit):
            ax.plot(*positions[np.array(hit)].mean(axis=0), "*", color="red", ms=16, mec="k", label="collision",
                    zorder=5)
            return

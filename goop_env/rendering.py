"""Frames of a goop episode, drawn with highway-env's graphics.

``Renderer(env).render("rgb_array")`` draws the environment's current state: the road with
highway-env's ``RoadGraphics`` (its lanes and lane markings, the verges shaded green and the ground
beyond the drivable area's hard limit brown), every
vehicle as a highway-env ``Vehicle`` through ``VehicleGraphics`` (the ambulance red, cars in
other colours, each labelled with its agent name), the overlays set with
``env.set_overlays`` (plans solid, predictions dashed, in the vehicle's colour), each agent's
goal as a cross, a ring of the collision radius around vehicles in a collision, and a caption
band: the time and, per agent, its preference order with the currently violated levels in red.

The camera follows the action: it is centred on the vehicles' centroid, but never so far that
the ambulance (or the first vehicle) leaves the middle 60 % of the frame.

:meth:`Renderer.draw` draws any joint state (a replay uses it without stepping an
environment). Frames are ``(H, W, 3)`` ``uint8`` arrays. ``render("human")`` shows the frame in
a pygame window (needs a display).
"""

from __future__ import annotations

import math
import os
from typing import Any, Mapping, Sequence

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402
from highway_env.road.graphics import RoadGraphics, WorldSurface  # noqa: E402
from highway_env.road.road import Road as HighwayRoad  # noqa: E402
from highway_env.vehicle.graphics import VehicleGraphics  # noqa: E402
from highway_env.vehicle.kinematics import Vehicle  # noqa: E402

from goop_env.preferences import colliding  # noqa: E402

__all__ = ["Renderer", "agent_colors", "violated_levels", "AMBULANCE_COLOR", "CAR_COLORS", "VIOLATION_THRESHOLD"]

AMBULANCE_COLOR = (235, 50, 50)
CAR_COLORS = ((100, 200, 255), (230, 200, 40), (60, 200, 60), (200, 0, 150), (255, 140, 0), (150, 110, 255),
              (0, 180, 170), (255, 120, 190), (170, 120, 60), (170, 170, 170))  # distinct up to 10 cars (traffic)
OFF_ROAD_COLOR = (70, 95, 70)  # the verges: drivable, off the road
BEYOND_LIMIT_COLOR = (95, 75, 60)  # beyond the hard limit of the drivable area (a crash)
PAVEMENT_COLOR = (190, 180, 165)  # a pedestrian pavement beyond the hard limit (a city's kerb)
CAPTION_BACKGROUND = (25, 25, 25)
CAPTION_TEXT = (235, 235, 235)
SATISFIED_COLOR = (120, 200, 120)
VIOLATED_COLOR = (255, 90, 90)
COLLISION_COLOR = (255, 150, 0)
VIOLATION_THRESHOLD = 1e-6  # a level counts as violated when its step violation exceeds this


def agent_colors(scenario: Any) -> dict[str, tuple[int, int, int]]:
    """RGB colour per player: the ambulance red, the cars cycling through :data:`CAR_COLORS`."""
    colors, k = {}, 0
    for p in scenario.players:
        if p.role == "ambulance":
            colors[p.name] = AMBULANCE_COLOR
        else:
            colors[p.name] = CAR_COLORS[k % len(CAR_COLORS)]
            k += 1
    return colors


def violated_levels(violations: Sequence[float], threshold: float = VIOLATION_THRESHOLD) -> list[int]:
    """Indices (0 = highest priority) of the levels whose violation exceeds ``threshold``."""
    return [k for k, v in enumerate(violations) if float(v) > threshold]


class Renderer:
    """Draws frames of ``env`` (a ``GoopEnv``); build once and reuse (the env caches it).

    Args:
        env: the environment (its road, scenario, model and agents are used).
        width: frame width [px] (even).
        scaling: zoom [px/m].
        margin: world space above and below the road [m].
    """

    def __init__(self, env: Any, width: int = 960, scaling: float = 6.0, margin: float = 6.0):
        if width < 64 or width % 2:
            raise ValueError(f"renderer width must be an even number of pixels >= 64, got {width!r}")
        if not scaling > 0:
            raise ValueError(f"renderer scaling must be positive [px/m], got {scaling!r}")
        self.env = env
        self.road = env.road
        self.agents = list(env.possible_agents)
        self.scaling = float(scaling)
        pygame.font.init()
        self._label_font = pygame.font.Font(None, 18)
        self._caption_font = pygame.font.Font(None, 20)
        self._line_height = 18
        world_height = int(math.ceil((self.road.y_max - self.road.y_min + 2 * margin) * scaling))
        world_height += world_height % 2
        caption_height = self._line_height * (len(self.agents) + 1) + 8
        caption_height += caption_height % 2
        self.width, self.world_height, self.caption_height = int(width), world_height, caption_height
        self.height = world_height + caption_height
        self._frame = pygame.Surface((self.width, self.height))
        self._world = WorldSurface((self.width, world_height), 0, pygame.Surface((self.width, world_height)))
        self._world.scaling = self.scaling
        self._highway_road = HighwayRoad(network=self.road.network)
        self._headings: dict[str, float] = {}
        self._window = None

    # -- public ------------------------------------------------------------------------------

    def render(self, mode: str = "rgb_array") -> np.ndarray | None:
        """Draw the environment's current state, overlays and violations; ``rgb_array`` returns the
        frame ``(H, W, 3) uint8``, ``human`` shows it in a window and returns ``None``."""
        env = self.env
        frame = self.draw(
            env.joint_state(),
            t=env.t,
            violations=getattr(env, "last_violations", None),
            overlays=getattr(env, "overlays", None),
        )
        if mode == "rgb_array":
            return frame
        if mode == "human":
            self._show()
            return None
        raise ValueError(f"render mode must be 'rgb_array' or 'human', got {mode!r}")

    def draw(
        self,
        states: np.ndarray,
        t: int = 0,
        violations: Mapping[str, Sequence[float]] | None = None,
        overlays: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> np.ndarray:
        """Draw one frame of joint state ``states`` (N, n) at step ``t``, with per-agent step
        ``violations`` (K values each) and ``overlays`` (``{"plans": {agent: (T, 2)}, "predictions":
        {...}}`` [m]). Returns the frame, ``(H, W, 3) uint8``."""
        states = np.asarray(states, dtype=float)
        scenario = self.env.scenario
        if states.shape[0] != len(self.agents):
            raise ValueError(f"states must have one row per agent {self.agents}, got shape {states.shape}")
        if t == 0:
            self._headings.clear()
        colors = agent_colors(scenario)
        positions = states[:, :2]
        collided = colliding(positions, scenario.collision_radius, scenario.collision_width)
        world = self._world
        world.move_display_window_to(self._camera_centre(positions))
        self._draw_road()
        for p, color in zip(scenario.players, colors.values()):
            self._draw_goal(p.goal, color)
        overlays = overlays or {}
        for agent, path in (overlays.get("predictions") or {}).items():
            if agent in colors:
                self._polyline(path, VehicleGraphics.lighten(colors[agent]), dashed=True)
        for agent, path in (overlays.get("plans") or {}).items():
            if agent in colors:
                self._polyline(path, colors[agent], dashed=False)
        for i, agent in enumerate(self.agents):
            self._draw_vehicle(agent, states[i], colors[agent], collided[i])
        self._draw_labels(states)
        self._frame.blit(world, (0, 0))
        self._draw_caption(t * scenario.dt, t, violations or {}, colors, any(collided))
        return np.ascontiguousarray(np.transpose(pygame.surfarray.array3d(self._frame), (1, 0, 2)), dtype=np.uint8)

    def close(self) -> None:
        if self._window is not None:
            pygame.display.quit()
            self._window = None

    # -- drawing -----------------------------------------------------------------------------

    def _camera_centre(self, positions: np.ndarray) -> np.ndarray:
        roles = [p.role for p in self.env.scenario.players]
        lead = roles.index("ambulance") if "ambulance" in roles else 0
        view = self.width / self.scaling
        x = float(np.clip(positions[:, 0].mean(), positions[lead, 0] - 0.3 * view, positions[lead, 0] + 0.3 * view))
        return np.array([x, 0.5 * (self.road.y_min + self.road.y_max)])

    def _draw_road(self) -> None:
        world = self._world
        RoadGraphics.display(self._highway_road, world)  # grey ground, highway-env lane markings
        edge = 0.3  # [m] keep the edge markings visible
        x0, y0 = world.origin
        x1, y1 = x0 + world.get_width() / world.scaling, y0 + world.get_height() / world.scaling
        length, lo, hi = self.road.length, self.road.y_min - edge, self.road.y_max + edge
        for rect in ((x0, y0, x1, lo), (x0, hi, x1, y1), (x0, lo, 0.0, hi), (length, lo, x1, hi)):
            self._fill_world_rect(*rect, OFF_ROAD_COLOR)
        limit_low, limit_high = self.road.lateral_limits()
        for rect in ((x0, y0, x1, limit_low), (x0, limit_high, x1, y1)):
            self._fill_world_rect(*rect, BEYOND_LIMIT_COLOR)
        if self.road.pavement > 0:  # pedestrians: the kerb is the hard limit
            width = self.road.pavement
            for rect in ((x0, limit_low - width, x1, limit_low), (x0, limit_high, x1, limit_high + width)):
                self._fill_world_rect(*rect, PAVEMENT_COLOR)

    def _fill_world_rect(self, xa: float, ya: float, xb: float, yb: float, color: tuple[int, int, int]) -> None:
        if xb <= xa or yb <= ya:
            return
        (pa, qa), (pb, qb) = self._world.pos2pix(xa, ya), self._world.pos2pix(xb, yb)
        pygame.draw.rect(self._world, color, pygame.Rect(pa, qa, max(pb - pa, 0), max(qb - qa, 0)))

    def _draw_goal(self, goal: Sequence[float], color: tuple[int, int, int]) -> None:
        if not self._world.is_visible(goal):
            return
        px, py = self._world.vec2pix(goal)
        r = max(self._world.pix(1.0), 3)
        pygame.draw.line(self._world, color, (px - r, py - r), (px + r, py + r), 3)
        pygame.draw.line(self._world, color, (px - r, py + r), (px + r, py - r), 3)

    def _polyline(self, path: Any, color: tuple[int, int, int], dashed: bool) -> None:
        points = np.asarray(path, dtype=float).reshape(-1, 2)
        if len(points) < 2 or not np.all(np.isfinite(points)):
            return
        pixels = [self._world.vec2pix(p) for p in points]
        if not dashed:
            pygame.draw.lines(self._world, color, False, pixels, 3)
            for p in pixels:
                pygame.draw.circle(self._world, color, p, 2)
            return
        for a, b in _dashes(np.asarray(pixels, dtype=float), dash=8.0, gap=6.0):
            pygame.draw.line(self._world, color, a, b, 2)

    def _draw_vehicle(self, agent: str, state: np.ndarray, color: tuple[int, int, int], collided: bool) -> None:
        world = self._world
        model = self.env.model
        vx, vy = (float(v) for v in model.velocity(state))
        speed = math.hypot(vx, vy)
        if speed > 0.3 or agent not in self._headings:
            heading = float(model.heading(state))
            if speed <= 0.3:  # standing still: face along the own lane
                lane = self.env.scenario.player(agent).lane
                heading = 0.0 if self.road.directions[lane] > 0 else math.pi
            self._headings[agent] = heading
        vehicle = Vehicle(None, state[:2], heading=self._headings[agent], speed=speed)
        vehicle.color = color
        VehicleGraphics.display(vehicle, world, offscreen=True)
        centre = world.vec2pix(state[:2])
        if collided:
            radius = max(world.pix(self.env.scenario.collision_radius), 4)
            pygame.draw.circle(world, COLLISION_COLOR, centre, radius, 2)

    def _draw_labels(self, states: np.ndarray) -> None:
        """Each vehicle's agent name above it, or below it when a nearby vehicle is above it (or
        an earlier label is in the way), so that labels do not cover vehicles side by side."""
        world, placed = self._world, []
        offset = world.pix(Vehicle.WIDTH / 2 + 0.4)
        xy = states[:, :2]
        for i, agent in enumerate(self.agents):
            text = self._label_font.render(agent, True, (15, 15, 15), (245, 245, 245))
            cx, cy = world.vec2pix(xy[i])
            above = text.get_rect(midbottom=(cx, cy - offset))
            below = text.get_rect(midtop=(cx, cy + offset))
            near = (np.abs(xy[:, 0] - xy[i, 0]) < 12.0) & (np.abs(xy[:, 1] - xy[i, 1]) < 5.0)
            near[i] = False
            upper = bool(np.any(near & (xy[:, 1] < xy[i, 1])))
            lower = bool(np.any(near & (xy[:, 1] > xy[i, 1])))
            if upper and lower:  # between two vehicles: behind it, on its own line
                rect = text.get_rect(midright=(cx - world.pix(Vehicle.LENGTH / 2 + 1.2), cy))
            else:
                rect = below if upper else above
            if rect.collidelist(placed) >= 0:
                other = above if rect is below else below
                rect = other if other.collidelist(placed) < 0 else rect
            placed.append(rect)
            world.blit(text, rect)

    def _draw_caption(
        self,
        time: float,
        t: int,
        violations: Mapping[str, Sequence[float]],
        colors: Mapping[str, tuple[int, int, int]],
        collision: bool,
    ) -> None:
        top = self.world_height
        pygame.draw.rect(self._frame, CAPTION_BACKGROUND, pygame.Rect(0, top, self.width, self.caption_height))
        font, lh = self._caption_font, self._line_height
        head = f"t = {time:5.1f} s   step {t}   {self.env.scenario.name}   (preferences, highest first; red = violated)"
        if collision:
            head += "   COLLISION"
        self._frame.blit(font.render(head, True, CAPTION_TEXT), (8, top + 4))
        for row, p in enumerate(self.env.scenario.players, start=1):
            y = top + 4 + row * lh
            pygame.draw.rect(self._frame, colors[p.name], pygame.Rect(8, y + 2, 12, 12))
            x = 26 + self._blit_text(p.name + ":", CAPTION_TEXT, 26, y) + 6
            x = max(x, 130)
            bad = set(violated_levels(violations.get(p.name, ())))
            for k, name in enumerate(p.preference.names):
                if k:
                    x += self._blit_text(" > ", CAPTION_TEXT, x, y)
                x += self._blit_text(name, VIOLATED_COLOR if k in bad else SATISFIED_COLOR, x, y)

    def _blit_text(self, text: str, color: tuple[int, int, int], x: int, y: int) -> int:
        surface = self._caption_font.render(text, True, color)
        self._frame.blit(surface, (x, y))
        return surface.get_width()

    def _show(self) -> None:
        if self._window is None:
            try:
                pygame.display.init()
                self._window = pygame.display.set_mode((self.width, self.height))
                pygame.display.set_caption(f"goop: {self.env.scenario.name}")
            except pygame.error as err:
                raise RuntimeError(f"cannot open a window for render_mode='human' ({err}); use 'rgb_array'") from err
            self._clock = pygame.time.Clock()
        pygame.event.pump()
        self._window.blit(self._frame, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.env.metadata["render_fps"])  # play at the real time rate


def _dashes(points: np.ndarray, dash: float, gap: float) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Split a polyline of pixel points (P, 2) into dash segments ``dash`` px long, ``gap`` apart."""
    out = []
    period = dash + gap
    s = 0.0  # arc length at the start of the current segment
    for a, b in zip(points[:-1], points[1:]):
        seg = float(np.hypot(*(b - a)))
        if seg == 0.0:
            continue
        u = (b - a) / seg
        start = -(s % period)
        while start < seg:
            lo, hi = max(start, 0.0), min(start + dash, seg)
            if hi > lo:
                out.append((tuple(a + lo * u), tuple(a + hi * u)))
            start += period
        s += seg
    return out

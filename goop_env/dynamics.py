"""Vehicle models, each written once and evaluated on numpy arrays or CasADi symbols.

States and controls are *component-first*: a state is indexed ``x[0], x[1], ...``, so the same
code runs on a CasADi column vector (one vehicle), a numpy vector of shape ``(n,)``, a numpy
array of shape ``(n, N)`` (N vehicles, or N time steps, at once) or a plain list of floats (one
vehicle; the result is then a list, which is what the environment uses for speed).

Units are SI: metres, seconds, m/s, m/s^2, radians. Every model's state begins with the
vehicle's position ``(px, py)`` [m] (``position(x)`` returns it), so the environment's hot loop
and the collision test read ``x[0], x[1]`` directly.

Bounds are part of the model: ``control_low``/``control_high`` bound every control (the
environment clips to them, the planner constrains to them) and ``speed_bounds`` bound the speed
where the model has a speed state (the environment clips, the planner constrains).

The model owns the meaning of its states and controls, so that no caller indexes them by hand:
``speed(x)``, ``state_low``/``state_high`` (the state bounds as arrays, for a planner's variable
bounds), ``clip_state(x)`` / ``clip_control(u)`` (what the environment applies),
``braking_control(x)``, ``control_from_acceleration(x, a_forward, a_left, direction)`` and
``infer_control(x, x_next)``.

CasADi is imported only when a model is evaluated on CasADi symbols (importing this module does
not load it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import math

import numpy as np

__all__ = ["DoubleIntegrator", "KinematicBicycle", "Model", "make_model", "MODELS", "is_symbolic"]


def is_symbolic(x: Any, u: Any = None) -> bool:
    """Whether ``x`` or ``u`` is a CasADi value (SX, MX, DM, or an element of one), without
    importing CasADi."""
    return type(x).__module__.startswith("casadi") or type(u).__module__.startswith("casadi")


def _casadi() -> Any:
    import casadi

    return casadi


def _stack(items: list[Any], symbolic: bool, like: Any = None) -> Any:
    """Stack components into a state: a CasADi column, a plain list when the input state was a
    list of floats (the environment's fast path), else a numpy array (components first)."""
    if symbolic:
        return _casadi().vertcat(*items)
    if isinstance(like, list):
        return items
    return np.array(items)


def _cos(v: Any) -> Any:
    return _casadi().cos(v) if is_symbolic(v) else np.cos(v)


def _sin(v: Any) -> Any:
    return _casadi().sin(v) if is_symbolic(v) else np.sin(v)


class _Semantics:
    """What both models answer the same way, from ``control_low``/``control_high``,
    ``speed_bounds`` and ``speed_index`` (the index of a speed state, or None)."""

    speed_index: int | None = None
    # whether step() evaluated by CasADi (on symbols, then numbers) gives exactly the floats of
    # step() on numbers: true when it is made of + - * / only (no library functions such as
    # sin, whose CasADi and numpy versions may differ in the last bit)
    exact_symbolic_step: bool = False

    def _numeric_step(self, x: list[float], u: list[float]) -> list[float]:
        """:meth:`step` on lists of floats (a model may supply a faster one with the same arithmetic)."""
        return self.step(x, u)

    @property
    def state_low(self) -> np.ndarray:
        """Lower bounds of the state, shape ``(n,)`` (``-inf`` where unbounded)."""
        low = np.full(self.state_dim, -np.inf)
        if self.speed_index is not None:
            low[self.speed_index] = self.speed_bounds[0]
        return low

    @property
    def state_high(self) -> np.ndarray:
        """Upper bounds of the state, shape ``(n,)`` (``inf`` where unbounded)."""
        high = np.full(self.state_dim, np.inf)
        if self.speed_index is not None:
            high[self.speed_index] = self.speed_bounds[1]
        return high

    def clip_state(self, x: Any, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> Any:
        """The state ``x`` (numeric: a list of floats or an array ``(n,)``) with its bounded
        components clipped to ``bounds = (low, high)`` (default: the model's ``state_low`` /
        ``state_high``; a player's own, e.g. its top speed, come from
        :meth:`goop_env.preferences.Context.clip_bounds`), as the environment applies them after
        a step. A list is returned as a new list (the environment's fast path)."""
        low, high = (self.state_low, self.state_high) if bounds is None else bounds
        y = list(x) if isinstance(x, list) else np.array(x, dtype=float)
        for i in range(self.state_dim):
            if y[i] < low[i]:
                y[i] = float(low[i])
            elif y[i] > high[i]:
                y[i] = float(high[i])
        return y

    def velocity_bounds(self, direction: float, max_speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State bounds ``(low, high)``, each ``(n,)``, of a vehicle that drives forwards in
        ``direction`` (+1: +x, -1: -x) at up to ``max_speed`` [m/s] (None: the model's own limit):
        it neither reverses nor exceeds its top speed. Unbounded components are ``-inf``/``inf``."""
        raise NotImplementedError

    def reachable_box(self, low: Any, high: Any, steps: int, bounds: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """A box ``(low, high)``, each ``(n,)`` and finite, that holds every state reached in at
        most ``steps`` steps from a start state in the box ``[low, high]`` under any controls in
        the control box, each step clipped to ``bounds`` as :meth:`clip_state` does (the start
        state itself is not clipped: the box also holds it). Conservative, not tight: what the
        environment's observation bounds are made of."""
        raise NotImplementedError

    def speed_bound(self, low: Any, high: Any) -> float:
        """The largest speed [m/s] of a state in the box ``[low, high]`` (at a corner: the speed
        is convex in the state), at least 1 m/s (a scale to normalise by)."""
        n = self.state_dim
        corners = np.array(np.meshgrid(*[[low[i], high[i]] for i in range(n)], indexing="ij")).reshape(n, -1)
        return max(float(np.max(self.speed(corners))), 1.0)

    def _bounded(self, start_low: np.ndarray, start_high: np.ndarray, low: np.ndarray, high: np.ndarray,
                 bounds: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
        """The reached range ``[low, high]`` cut to ``bounds`` (and the model's own state bounds),
        joined with the start box."""
        b_low, b_high = (self.state_low, self.state_high) if bounds is None else bounds
        b_low, b_high = np.maximum(b_low, self.state_low), np.minimum(b_high, self.state_high)
        return (np.minimum(start_low, np.maximum(low, b_low)), np.maximum(start_high, np.minimum(high, b_high)))

    def clip_control(self, u: Any) -> np.ndarray:
        """``u`` clipped to ``[control_low, control_high]``, shape ``(m,)`` (or ``(T, m)``)."""
        return np.clip(np.asarray(u, dtype=float), self.control_low, self.control_high)

    def clip_components(self, items: Any) -> np.ndarray:
        """A control given component-first, ``(m,)`` or ``(m, ...)`` (e.g. ``(m, N, B)`` for N
        vehicles of B games), clipped to ``[control_low, control_high]``."""
        u = np.asarray(items, dtype=float)
        shape = (-1,) + (1,) * (u.ndim - 1)
        return np.clip(u, self.control_low.reshape(shape), self.control_high.reshape(shape))

    def full_throttle_travel(self, speed: Any, steps: int, top_speed: float | None = None) -> Any:
        """The distance [m] a vehicle covers along its direction of travel in ``steps`` steps
        from ``speed`` [m/s] at full acceleration ``accel_max`` and no steering, its speed
        clipped to ``top_speed`` [m/s] (None: the model's limit) after every step, as the
        environment steps it: the ceiling of what any policy can drive. ``speed``: a float or an
        array ``(B,)``."""
        a, dt = self.accel_max, self.dt
        top = math.inf if top_speed is None else float(top_speed)
        if self.speed_index is not None:
            top = min(top, float(self.speed_bounds[1]))
        if steps <= 0:
            return 0.0 if np.ndim(speed) == 0 else np.zeros(np.shape(speed))
        # the speed at the start of step k is speed (k = 0), then min(speed + k a dt, top): n of the
        # steps accelerate (their speeds an arithmetic series), the others cruise at the top speed
        v0 = np.asarray(speed, dtype=float)
        climbing = np.ceil(np.maximum(top - v0, 0.0) / (a * dt)) if math.isfinite(top) else np.full(v0.shape, steps)
        n = np.where(v0 >= top, 1.0, np.minimum(climbing, steps))
        travel = dt * (n * v0 + a * dt * np.where(v0 >= top, 0.0, n * (n - 1) / 2) + (steps - n) * min(top, 1e300))
        travel = travel + steps * self._travel_per_step_at_full_throttle
        return float(travel) if travel.ndim == 0 else travel

    # the distance [m] a step adds on top of ``dt`` times the speed at its start, at full throttle
    _travel_per_step_at_full_throttle: float = 0.0
    # [m/s] added to the speed in :meth:`braking_travel` so that the smooth formula bounds the
    # stepped travel from above (the bicycle's Euler step moves at the speed of the step's start)
    _braking_lead: float = 0.0

    def braking_travel(self, speed: Any, t: Any) -> Any:
        """The distance [m] covered in ``t`` [s] from ``speed`` [m/s] braking at ``accel_max``
        until standstill: ``v t - a t^2 / 2 + a / 2 max(0, t - v / a)^2`` (``v^2 / 2a`` once
        stopped), with ``v`` the speed plus the model's lead, so that it bounds the environment's
        stepped travel from above (within ``a dt^2 / 8``). C^1 in both; numeric (broadcasting) or
        symbolic."""
        a = self.accel_max
        v = speed + self._braking_lead
        stop = t - v / a
        late = _casadi().fmax(stop, 0.0) if is_symbolic(speed, t) else np.maximum(stop, 0.0)
        return v * t - 0.5 * a * t * t + 0.5 * a * late * late

    def contingency_position(self, x: Any, t: Any, brake: bool = True) -> tuple[Any, Any]:
        """The position ``(px, py)`` [m] at ``t`` [s] after the state ``x`` of the *contingency*
        manoeuvre: braking at ``accel_max`` along the road until standstill, the lateral position
        held (the safety manoeuvre a planner keeps clear after its horizon); ``brake=False``: the
        speed kept instead. Numeric (``t`` an array: arrays) or symbolic."""
        raise NotImplementedError

    def _travel(self, speed: Any, t: Any, brake: bool) -> Any:
        return self.braking_travel(speed, t) if brake else speed * t

    def roll_out(self, x0: Any, U: Any, bounds: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """States ``(T + 1, n)`` reached from ``x0`` ``(n,)`` under the controls ``U`` ``(T, m)``
        clipped to their bounds (also returned), exactly as the environment steps a vehicle:
        ``clip_state(step(x, clip_control(u)), bounds)``."""
        U = self.clip_control(U)
        # on lists of floats (the environment's fast path): the same floating-point operations,
        # without an array per step
        low, high = (self.state_low, self.state_high) if bounds is None else bounds
        low, high = np.asarray(low, float).tolist(), np.asarray(high, float).tolist()
        n = self.state_dim
        bounded = [i for i in range(n) if low[i] > -math.inf or high[i] < math.inf]  # the others never clip
        step = self._numeric_step
        x = np.asarray(x0, dtype=float).reshape(n).tolist()
        rows = [x]
        for u in U.tolist():
            x = step(x, u)  # a new list (of floats, or numpy float64 scalars: the same values)
            for i in bounded:
                if x[i] < low[i]:
                    x[i] = low[i]
                elif x[i] > high[i]:
                    x[i] = high[i]
            rows.append(x)
        return np.array(rows, dtype=float).reshape(U.shape[0] + 1, n), U


@dataclass(frozen=True)
class DoubleIntegrator(_Semantics):
    """Planar double integrator, the model of the reference Julia code.

    state ``x = (px, py, vx, vy)`` [m, m, m/s, m/s]; control ``u = (ax, ay)`` [m/s^2], each in
    ``[-accel_max, accel_max]``. Exact zero-order-hold discretisation with step ``dt`` [s]::

        p' = p + dt v + dt^2 / 2 a,    v' = v + dt a
    """

    dt: float = 0.1
    accel_max: float = 5.0

    name = "double_integrator"
    state_dim = 4
    control_dim = 2
    state_names = ("px", "py", "vx", "vy")
    control_names = ("ax", "ay")
    speed_bounds = None

    def __post_init__(self) -> None:
        _check_positive("dt", self.dt)
        _check_positive("accel_max", self.accel_max)

    @property
    def control_low(self) -> np.ndarray:
        return np.full(2, -self.accel_max)

    @property
    def control_high(self) -> np.ndarray:
        return np.full(2, self.accel_max)

    def step(self, x: Any, u: Any) -> Any:
        """Next state from state ``x`` and control ``u`` (numpy or CasADi)."""
        return _stack(self._step_items(x, u), is_symbolic(x, u), x)

    def _step_items(self, x: Any, u: Any) -> list[Any]:
        """The next state's components (the same arithmetic on numbers, arrays or symbols); on
        lists of floats it is :meth:`step` without the type tests (``roll_out``'s fast path)."""
        dt = self.dt
        h = 0.5 * dt * dt
        return [
            x[0] + dt * x[2] + h * u[0],
            x[1] + dt * x[3] + h * u[1],
            x[2] + dt * u[0],
            x[3] + dt * u[1],
        ]

    _numeric_step = _step_items
    exact_symbolic_step = True  # + and * only

    @property
    def _travel_per_step_at_full_throttle(self) -> float:
        return 0.5 * self.dt * self.dt * self.accel_max

    def position(self, x: Any) -> tuple[Any, Any]:
        return x[0], x[1]

    def velocity(self, x: Any) -> tuple[Any, Any]:
        return x[2], x[3]

    def longitudinal_acceleration(self, x: Any, u: Any, direction: float) -> Any:
        """Acceleration along the road's x axis times ``direction`` (+1 or -1) [m/s^2]."""
        return direction * u[0]

    def state_from_velocity(self, px: float, py: float, vx: float, vy: float) -> np.ndarray:
        """State from a position [m] and a velocity [m/s]."""
        return np.array([px, py, vx, vy], dtype=float)

    def heading(self, x: np.ndarray) -> np.ndarray:
        """Heading of the velocity [rad] (numeric only; used for drawing)."""
        return np.arctan2(x[3], x[2])

    def speed(self, x: Any) -> Any:
        """Speed ``|v|`` [m/s] (numeric or symbolic)."""
        return (x[2] * x[2] + x[3] * x[3]) ** 0.5

    def velocity_bounds(self, direction: float, max_speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The velocity along the road, ``direction * vx``, in ``[0, max_speed]`` [m/s] (no
        reversing); ``vy`` free."""
        top = np.inf if max_speed is None else float(max_speed)
        low, high = self.state_low, self.state_high
        low[2], high[2] = (0.0, top) if direction > 0 else (-top, 0.0)
        return low, high

    def reachable_box(self, low: Any, high: Any, steps: int, bounds: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`_Semantics.reachable_box`: each velocity component changes by at most
        ``accel_max * dt`` per step (then is clipped to ``bounds``), and a step moves each position
        component by at most ``dt * (|v| + accel_max * dt / 2)`` with ``|v|`` that component's
        largest reachable magnitude."""
        low, high = np.array(low, float), np.array(high, float)
        dv = self.accel_max * self.dt * steps
        reached_low, reached_high = low.copy(), high.copy()
        reached_low[2:] -= dv
        reached_high[2:] += dv
        v_low, v_high = self._bounded(low, high, reached_low, reached_high, bounds)
        speed = np.maximum(np.abs(v_low[2:]), np.abs(v_high[2:]))
        reach = steps * self.dt * (speed + 0.5 * self.accel_max * self.dt)
        out_low, out_high = v_low.copy(), v_high.copy()
        out_low[:2], out_high[:2] = low[:2] - reach, high[:2] + reach
        return out_low, out_high

    def contingency_position(self, x: Any, t: Any, brake: bool = True) -> tuple[Any, Any]:
        """See :meth:`_Semantics.contingency_position`: ``vx`` braked at ``accel_max`` (exact for
        this model, whose step is exact), the sideways motion stopped at ``lateral_stop`` (its end
        point, held from the start: the two axes brake independently)."""
        speed = (x[2] * x[2] + 1e-6) ** 0.5
        along = x[2] / speed * self._travel(speed, t, brake)
        return x[0] + along, self.lateral_stop(x) + 0.0 * along

    def lateral_stop(self, x: Any) -> Any:
        """The lateral position ``py`` [m] at which the vehicle's sideways motion can be stopped
        at the full lateral deceleration: ``py + vy |vy| / (2 accel_max)`` (numeric or symbolic;
        ``|vy|`` smoothed by 1e-6 m^2/s^2). Planners keep it within the drivable area at the end
        of the horizon, so that re-planning stays feasible."""
        return x[1] + x[3] * (x[3] * x[3] + 1e-6) ** 0.5 / (2.0 * self.accel_max)

    def braking_control(self, x: Any) -> np.ndarray:
        """The control ``(m,)`` that slows the vehicle down as hard as allowed without reversing:
        the velocity's opposite, capped at ``accel_max`` [m/s^2] in norm."""
        u = -np.array([float(x[2]), float(x[3])]) / self.dt
        norm = float(np.hypot(u[0], u[1]))
        if norm > self.accel_max:
            u *= self.accel_max / norm
        return self.clip_control(u)

    def control_from_acceleration(self, x: Any, a_forward: float, a_left: float, direction: float) -> np.ndarray:
        """The control ``(m,)`` that gives the acceleration ``a_forward`` along the road direction
        ``direction`` (+1: +x, -1: -x) and ``a_left`` to its left [m/s^2], clipped (on arrays of
        one shape, component-first: ``(m, *shape)``)."""
        return self.clip_components([direction * a_forward, direction * a_left])

    def infer_control(self, x: Any, x_next: Any) -> np.ndarray:
        """The control ``(m,)`` that took state ``x`` to ``x_next`` in one step (exact)."""
        return np.array([float(x_next[2]) - float(x[2]), float(x_next[3]) - float(x[3])]) / self.dt


@dataclass(frozen=True)
class KinematicBicycle(_Semantics):
    """Kinematic bicycle with rear-axle reference and slip angle.

    state ``x = (px, py, heading, speed)`` [m, m, rad, m/s]; control ``u = (a, delta)``: acceleration
    in ``[-accel_max, accel_max]`` [m/s^2] and front steering angle in ``[-steer_max, steer_max]``
    [rad]. Speed is bounded to ``[0, speed_max]`` [m/s]. Forward Euler with step ``dt`` [s]::

        beta = atan(lr / (lf + lr) tan delta)
        p' = p + dt v (cos(theta + beta), sin(theta + beta))
        theta' = theta + dt v / lr sin beta,    v' = v + dt a
    """

    dt: float = 0.1
    accel_max: float = 5.0
    steer_max: float = 0.5
    speed_max: float = 40.0
    lf: float = 1.5
    lr: float = 1.5

    name = "kinematic_bicycle"
    speed_index = 3
    state_dim = 4
    control_dim = 2
    state_names = ("px", "py", "heading", "speed")
    control_names = ("accel", "steer")

    def __post_init__(self) -> None:
        for field in ("dt", "accel_max", "steer_max", "speed_max", "lf", "lr"):
            _check_positive(field, getattr(self, field))

    @property
    def speed_bounds(self) -> tuple[float, float]:
        return (0.0, self.speed_max)

    @property
    def control_low(self) -> np.ndarray:
        return np.array([-self.accel_max, -self.steer_max])

    @property
    def control_high(self) -> np.ndarray:
        return np.array([self.accel_max, self.steer_max])

    def step(self, x: Any, u: Any) -> Any:
        """Next state from state ``x`` and control ``u`` (numpy or CasADi); speed not clipped here."""
        symbolic = is_symbolic(x, u)
        atan = _casadi().atan if symbolic else np.arctan
        tan = _casadi().tan if symbolic else np.tan
        beta = atan(self.lr / (self.lf + self.lr) * tan(u[1]))
        dt = self.dt
        items = [
            x[0] + dt * x[3] * _cos(x[2] + beta),
            x[1] + dt * x[3] * _sin(x[2] + beta),
            x[2] + dt * x[3] / self.lr * _sin(beta),
            x[3] + dt * u[0],
        ]
        return _stack(items, symbolic, x)

    def _numeric_step(self, x: list[float], u: list[float]) -> list[float]:
        """:meth:`step` on lists of floats, the same arithmetic and numpy's functions (so the values
        are those of :meth:`step` on arrays), the result a list of floats."""
        beta = float(np.arctan(self.lr / (self.lf + self.lr) * float(np.tan(u[1]))))
        dt = self.dt
        return [
            x[0] + dt * x[3] * float(np.cos(x[2] + beta)),
            x[1] + dt * x[3] * float(np.sin(x[2] + beta)),
            x[2] + dt * x[3] / self.lr * float(np.sin(beta)),
            x[3] + dt * u[0],
        ]

    def position(self, x: Any) -> tuple[Any, Any]:
        return x[0], x[1]

    def velocity(self, x: Any) -> tuple[Any, Any]:
        return x[3] * _cos(x[2]), x[3] * _sin(x[2])

    def longitudinal_acceleration(self, x: Any, u: Any, direction: float) -> Any:
        """Acceleration along the direction of travel [m/s^2] (``direction`` is unused)."""
        return u[0]

    def state_from_velocity(self, px: float, py: float, vx: float, vy: float) -> np.ndarray:
        """State from a position [m] and a velocity [m/s] (heading along the velocity)."""
        return np.array([px, py, np.arctan2(vy, vx), np.hypot(vx, vy)], dtype=float)

    def heading(self, x: np.ndarray) -> np.ndarray:
        return x[2]

    def speed(self, x: Any) -> Any:
        """Speed [m/s], the state ``x[3]``."""
        return x[3]

    def velocity_bounds(self, direction: float, max_speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The speed in ``[0, min(speed_max, max_speed)]`` [m/s] (``direction`` is unused: the
        bicycle drives along its heading)."""
        low, high = self.state_low, self.state_high
        if max_speed is not None:
            high[3] = min(high[3], float(max_speed))
        return low, high

    def reachable_box(self, low: Any, high: Any, steps: int, bounds: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`_Semantics.reachable_box`: the speed changes by at most ``accel_max * dt``
        per step (then is clipped to ``bounds``), a step moves each position component by at most
        ``dt * v`` and turns the heading by at most ``dt * v / lr * sin(beta_max)``, with ``v``
        the largest reachable speed and ``beta_max`` the slip angle at full steer."""
        low, high = np.array(low, float), np.array(high, float)
        dv = self.accel_max * self.dt * steps
        reached_low, reached_high = low.copy(), high.copy()
        reached_low[3] -= dv
        reached_high[3] += dv
        out_low, out_high = self._bounded(low, high, reached_low, reached_high, bounds)
        v = max(abs(float(out_low[3])), abs(float(out_high[3])))
        beta = math.atan(self.lr / (self.lf + self.lr) * math.tan(self.steer_max))
        turn, reach = steps * self.dt * v / self.lr * math.sin(beta), steps * self.dt * v
        out_low[:3] = low[:3] - [reach, reach, turn]
        out_high[:3] = high[:3] + [reach, reach, turn]
        return out_low, out_high

    @property
    def _braking_lead(self) -> float:
        return 0.5 * self.accel_max * self.dt

    def contingency_position(self, x: Any, t: Any, brake: bool = True) -> tuple[Any, Any]:
        """See :meth:`_Semantics.contingency_position`: the travel along the heading's x
        component, ``py`` held (the bicycle turns its heading back to the road's within a
        fraction of a step: at 14 m/s and full steer, 0.08 rad in 0.03 s)."""
        along = _cos(x[2]) * self._travel(x[3], t, brake)
        return x[0] + along, x[1] + 0.0 * along

    def lateral_stop(self, x: Any) -> Any:
        """None: the bicycle's sideways motion is its heading's, stopped by steering, not by a
        lateral acceleration bound; planners add no terminal condition for it."""
        return None

    def braking_control(self, x: Any) -> np.ndarray:
        """Full deceleration (down to standstill in one step at most) and no steering."""
        return self.clip_control([-min(self.accel_max, float(x[3]) / self.dt), 0.0])

    def control_from_acceleration(self, x: Any, a_forward: float, a_left: float, direction: float) -> np.ndarray:
        """The control ``(m,)`` for a longitudinal acceleration ``a_forward`` and a lateral one
        ``a_left`` (to the vehicle's left) [m/s^2]: the acceleration itself and the steering angle
        of the kinematic turn rate ``a_left / v`` (``v`` at least 1 m/s), clipped. ``direction``
        is unused (the bicycle's controls are in its own frame). On arrays of one shape,
        component-first: ``(m, *shape)``."""
        v = np.maximum(x[3], 1.0)
        a_forward = a_forward + 0.0 * v  # the shape of the states'
        return self.clip_components([a_forward, np.arctan2(a_left * (self.lf + self.lr), v * v)])

    def infer_control(self, x: Any, x_next: Any) -> np.ndarray:
        """The control ``(m,)`` that took ``x`` to ``x_next`` in one step: the speed change per
        ``dt`` and the steering angle of the heading change (0 at standstill); exact unless the
        speed was clipped."""
        v = float(x[3])
        accel = (float(x_next[3]) - v) / self.dt
        if abs(v) < 1e-9:
            return np.array([accel, 0.0])
        sin_beta = (float(x_next[2]) - float(x[2])) * self.lr / (self.dt * v)
        beta = math.asin(min(1.0, max(-1.0, sin_beta)))
        return np.array([accel, math.atan(math.tan(beta) * (self.lf + self.lr) / self.lr)])


Model = DoubleIntegrator | KinematicBicycle
MODELS: dict[str, type] = {"double_integrator": DoubleIntegrator, "kinematic_bicycle": KinematicBicycle}


def make_model(name: str, **params: float) -> Model:
    """Build a model by name (``double_integrator`` or ``kinematic_bicycle``)."""
    if name not in MODELS:
        raise ValueError(f"unknown dynamics model {name!r}; expected one of {sorted(MODELS)}")
    cls = MODELS[name]
    fields = set(cls.__dataclass_fields__)
    unknown = set(params) - fields
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)} for model {name!r}; expected {sorted(fields)}")
    return cls(**params)


def _check_positive(field: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
        raise ValueError(f"dynamics field {field!r} must be a positive finite number, got {value!r}")

"""Vehicle models, each written once and evaluated on numpy arrays or CasADi symbols.

States and controls are *component-first*: a state is indexed ``x[0], x[1], ...``, so the same
code runs on a CasADi column vector (one vehicle), a numpy vector of shape ``(n,)``, a numpy
array of shape ``(n, N)`` (N vehicles, or N time steps, at once) or a plain list of floats (one
vehicle; the result is then a list, which is what the environment uses for speed).

Units are SI: metres, seconds, m/s, m/s^2, radians.

Bounds are part of the model: ``control_low``/``control_high`` bound every control (the
environment clips to them, the planner constrains to them) and ``speed_bounds`` bound the speed
where the model has a speed state (the environment clips, the planner constrains).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["DoubleIntegrator", "KinematicBicycle", "Model", "make_model", "MODELS"]


_SYMBOLIC = (ca.SX, ca.MX, ca.DM)


def _is_symbolic(x: Any, u: Any = None) -> bool:
    return isinstance(x, _SYMBOLIC) or isinstance(u, _SYMBOLIC)


def _stack(items: list[Any], symbolic: bool, like: Any = None) -> Any:
    """Stack components into a state: a CasADi column, a plain list when the input state was a
    list of floats (the environment's fast path), else a numpy array (components first)."""
    if symbolic:
        return ca.vertcat(*items)
    if isinstance(like, list):
        return items
    return np.array(items)


def _cos(v: Any) -> Any:
    return ca.cos(v) if _is_symbolic(v) else np.cos(v)


def _sin(v: Any) -> Any:
    return ca.sin(v) if _is_symbolic(v) else np.sin(v)


@dataclass(frozen=True)
class DoubleIntegrator:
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
        dt = self.dt
        h = 0.5 * dt * dt
        items = [
            x[0] + dt * x[2] + h * u[0],
            x[1] + dt * x[3] + h * u[1],
            x[2] + dt * u[0],
            x[3] + dt * u[1],
        ]
        return _stack(items, _is_symbolic(x, u), x)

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


@dataclass(frozen=True)
class KinematicBicycle:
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
        symbolic = _is_symbolic(x, u)
        atan = ca.atan if symbolic else np.arctan
        tan = ca.tan if symbolic else np.tan
        beta = atan(self.lr / (self.lf + self.lr) * tan(u[1]))
        dt = self.dt
        items = [
            x[0] + dt * x[3] * _cos(x[2] + beta),
            x[1] + dt * x[3] * _sin(x[2] + beta),
            x[2] + dt * x[3] / self.lr * _sin(beta),
            x[3] + dt * u[0],
        ]
        return _stack(items, symbolic, x)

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

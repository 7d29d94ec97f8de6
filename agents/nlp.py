"""One builder for the planners' parametric NLPs (CasADi ``nlpsol``), stage by stage.

A problem is a sequence of stages ``t = 0 .. N``. Each stage holds *state* variables and
*control* variables (the last stage only states), its *gap-closing* rows (the dynamics from stage
``t`` to ``t + 1``, ``= 0``, as many as stage ``t + 1`` has states) and its *path* constraints
``low <= g_t <= high``. :meth:`StageNLP.build` packs them stage-major, which is the layout
fatrop expects::

    w = [states_0, controls_0, states_1, controls_1, ..., states_N]
    g = [gaps_0, path_0, gaps_1, path_1, ..., path_N]

and returns a :class:`CompiledNLP`: the ``nlpsol``, the bound arrays, the index maps (name ->
indices, one row per stage the name occurs in) and, for fatrop, the structure
(``N``, ``nx``, ``nu``, ``ng``) derived from the stage layout. A problem without stages (the
coupled baseline) is a single stage ``N = 0``.

Options have one rule: :func:`default_solver_options` of the solver, then the structure, then
the caller's options, merged in that order, nested dicts merged key by key (:func:`merge_options`).

:func:`call_solver` (arguments converted by CasADi) and :func:`call_buffer` (on preallocated
arrays, :class:`NumericFunction`) are the two places a solver is called: warm starts, wall time,
and a solver failure (CasADi's ``RuntimeError`` inside the call) reported in the result, never raised.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import threading
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

import casadi as ca
import numpy as np

from agents.options import SOLVERS

__all__ = [
    "StageNLP",
    "CompiledNLP",
    "SolverCall",
    "NumericFunction",
    "call_solver",
    "call_buffer",
    "default_solver_options",
    "jit_options",
    "warm_solver_options",
    "first_level_solver_options",
    "merge_options",
]


def default_solver_options(solver: str) -> dict[str, Any]:
    """Options tuned for these small, warm-started problems. Every level is scaled to O(1)
    (see :class:`agents.lexibr.problem.LevelProblem`); fatrop stops at 1e-4 (below the
    lexicographic tolerance, 1e-3 relative; feasibility is checked numerically afterwards
    anyway), ~10 % faster than 1e-6. IPOPT keeps 1e-6: at 1e-4 the closed-loop city rollout of
    Result 1 changes qualitatively.

    fatrop starts its barrier at ``mu_init`` 1e-5 (default 0.1) with the slacks of the
    inequalities pushed 0.1 into the interior (``bound_push``, default 0.01): every solve starts
    from a good guess (the shifted plan, the previous level's solution), so a barrier restarted
    at 0.1 only walks back to it; on ``overtake`` (T = 20) 14.5 -> 8.9 iterations per solve,
    -27 % CPU per solve (this fatrop takes no dual warm start: ``warm_start_init_point`` is
    rejected). A lexicographic player's first level overrides this start with fatrop's own
    (:func:`first_level_solver_options`)."""
    if solver == "ipopt":
        return {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": 200,
            "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-6,
            "ipopt.mu_strategy": "adaptive",
        }
    if solver == "fatrop":
        return {
            "print_time": False,
            "fatrop": {"print_level": 0, "max_iter": 200, "tol": 1e-4, "mu_init": 1e-5, "bound_push": 0.1},
        }
    if solver == "sqp":
        return {
            "print_time": False,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "qpsol": "qrqp",
            "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
            "max_iter": 50,
            "convexify_strategy": "regularize",
        }
    raise ValueError(f"unknown solver {solver!r}; expected one of {SOLVERS}")


def first_level_solver_options(solver: str) -> dict[str, Any] | None:
    """Options of a player's first (highest) level problem (None: the solver's defaults of
    :func:`default_solver_options`). fatrop: its own barrier start (``mu_init`` 0.1,
    ``bound_push`` 0.01). The first level is solved from the shifted plan of the previous stage,
    not from an earlier level's optimum, and it decides the behaviour (pass or stay behind): a
    barrier restarted small keeps the solve near that plan (measured with
    ``scripts/planner_goal_rate.py``: docs/research-history.md). The later levels keep the small
    start; there the first level's optimum bounds the solve."""
    if solver == "fatrop":
        return {"fatrop": {"mu_init": 0.1, "bound_push": 0.01}}
    return None


def warm_solver_options(solver: str) -> dict[str, Any] | None:
    """Options of a second instance of a level problem, for a start that is already close to
    the level's optimum (None: the solver gets none). fatrop: the inequalities' slacks pushed
    only 1e-4 into the interior (``bound_push``, 0.1 in :func:`default_solver_options`). A push
    of 0.1 moves a nearly optimal start away from its active constraints and the barrier walks
    back in ~6 iterations (from the converged point itself: 6.5 iterations at 0.1, 3.0 at 1e-3);
    from an ordinary start the large push is the better one (8.4 against 9.5 iterations per
    solve on ``overtake``). Which starts count as close is the caller's choice (see
    :meth:`agents.lexibr.best_response.LexicographicBestResponse.respond`). This fatrop takes no
    dual warm start, so this is its counterpart of IPOPT's ``warm_start_bound_push``."""
    if solver == "fatrop":
        return {"fatrop": {"bound_push": 1e-4}}
    return None


def jit_options(opts: Mapping[str, Any]) -> dict[str, Any]:
    """``opts`` with CasADi's just-in-time compilation of the NLP functions completed when
    ``"jit": True`` is asked for without a ``"compiler"``: gcc ``-O1`` through the caching
    wrapper :mod:`agents.jit_cc` (an NLP compiled before is not compiled again; the source is
    written with a fixed name in a temporary folder, see :func:`_nlpsol`). Off by default: a
    first build compiles for ~1-3 s per NLP."""
    opts = dict(opts)
    if not opts.get("jit") or "compiler" in opts:
        return opts
    import shlex
    import sys
    from pathlib import Path

    from agents import jit_cc

    wrapper = Path(jit_cc.__file__).resolve()
    opts.update(compiler="shell", jit_temp_suffix=False, jit_cleanup=False)  # the same source text, so the cache hits
    command = f"{shlex.quote(sys.executable)} {shlex.quote(str(wrapper))} gcc"
    opts["jit_options"] = merge_options({"compiler": command, "flags": ["-O1"],
                                         "cleanup": False}, opts.get("jit_options"))
    return opts


def merge_options(*layers: Mapping[str, Any] | None) -> dict[str, Any]:
    """The option dicts ``layers`` merged left to right (later wins); a key whose value is a
    dict in both is merged recursively, so ``{"fatrop": {"max_iter": 1}}`` keeps the other
    fatrop defaults."""
    merged: dict[str, Any] = {}
    for layer in layers:
        for key, value in (layer or {}).items():
            if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
                merged[key] = merge_options(merged[key], value)
            else:
                merged[key] = dict(value) if isinstance(value, Mapping) else value
    return merged


class StageNLP:
    """A parametric NLP assembled stage by stage over stages ``0 .. N`` (see the module doc).

    Variables and constraints are given with CasADi SX column vectors; bounds are scalars or
    arrays of the vector's size. A name given to several stages yields one index row per stage
    (all of the same size)."""

    def __init__(self, N: int = 0):
        if not isinstance(N, int) or N < 0:
            raise ValueError(f"the number of stages N must be an integer >= 0, got {N!r}")
        self.N = N
        self._states: list[list[_Block]] = [[] for _ in range(N + 1)]
        self._controls: list[list[_Block]] = [[] for _ in range(N + 1)]
        self._gaps: list[list[_Block]] = [[] for _ in range(N + 1)]
        self._paths: list[list[_Block]] = [[] for _ in range(N + 1)]

    def state(self, name: str, sym: Any, low: Any = -np.inf, high: Any = np.inf, *, stage: int = 0) -> None:
        """A state variable ``sym`` of ``stage`` with bounds ``low <= sym <= high``."""
        self._states[self._stage(stage)].append(_Block.of(name, sym, low, high))

    def control(self, name: str, sym: Any, low: Any = -np.inf, high: Any = np.inf, *, stage: int = 0) -> None:
        """A control variable ``sym`` of ``stage`` (not the last) with bounds."""
        if self._stage(stage) == self.N and self.N > 0:
            raise ValueError(f"the last stage {self.N} has no controls (control {name!r})")
        self._controls[stage].append(_Block.of(name, sym, low, high))

    def gap(self, expr: Any, *, stage: int, name: str = "") -> None:
        """Gap-closing rows ``expr = 0`` from ``stage`` to ``stage + 1`` (the dynamics)."""
        if not 0 <= stage < self.N:
            raise ValueError(f"gap rows link stage t to t + 1 for t in [0, {self.N - 1}], got {stage!r}")
        self._gaps[stage].append(_Block.of(name, expr, 0.0, 0.0))

    def constraint(self, expr: Any, low: Any = 0.0, high: Any = 0.0, *, stage: int = 0, name: str = "") -> None:
        """Path constraint rows ``low <= expr <= high`` of ``stage``."""
        self._paths[self._stage(stage)].append(_Block.of(name, expr, low, high))

    @property
    def variables(self) -> Any:
        """Every variable stacked as the NLP's ``w`` (stage-major), e.g. for a proximal objective."""
        return _stack(self._variables())

    def build(self, name: str, solver: str, objective: Any, parameters: Any,
              options: Mapping[str, Any] | None = None) -> CompiledNLP:
        """The ``nlpsol`` of ``min objective`` over the variables with parameters ``parameters``
        (an SX column), solved by ``solver`` (one of :data:`agents.options.SOLVERS`), with
        ``options`` merged over the defaults (see :func:`merge_options`)."""
        t0 = time.perf_counter()
        variables = self._variables()
        rows = [b for t in range(self.N + 1) for b in self._gaps[t] + self._paths[t]]
        nx = [sum(b.size for b in blocks) for blocks in self._states]
        for t in range(self.N):
            n_gap = sum(b.size for b in self._gaps[t])
            if n_gap != nx[t + 1]:
                raise ValueError(f"stage {t} has {n_gap} gap rows for the {nx[t + 1]} states of stage {t + 1}")
        structure = {
            "structure_detection": "manual",
            "N": self.N,
            "nx": nx,
            "nu": [sum(b.size for b in blocks) for blocks in self._controls],
            "ng": [sum(b.size for b in blocks) for blocks in self._paths],
        }
        opts = jit_options(merge_options(default_solver_options(solver), structure if solver == "fatrop" else None,
                                         options))
        w, g = _stack(variables), _stack(rows)
        nlp = {"x": w, "p": parameters, "f": objective, "g": g}
        plugin = "sqpmethod" if solver == "sqp" else solver
        return CompiledNLP(
            name=name, solver_name=solver, solver=_nlpsol(name, plugin, nlp, opts), w=w, g=g, p=parameters,
            lbx=_concat([b.low for b in variables]), ubx=_concat([b.high for b in variables]),
            lbg=_concat([b.low for b in rows]), ubg=_concat([b.high for b in rows]),
            index=_index(variables), rows=_index(rows),
            structure=structure if solver == "fatrop" else None, options=opts,
            build_time=time.perf_counter() - t0)

    def _variables(self) -> list[_Block]:
        return [b for t in range(self.N + 1) for b in self._states[t] + self._controls[t]]

    def _stage(self, stage: int) -> int:
        if not 0 <= stage <= self.N:
            raise ValueError(f"stage must be in [0, {self.N}], got {stage!r}")
        return stage


@dataclass
class CompiledNLP:
    """A built NLP. ``solver`` the CasADi ``nlpsol``; ``w``, ``g``, ``p`` its symbols;
    ``lbx``/``ubx`` ``(nw,)`` and ``lbg``/``ubg`` ``(ng,)`` the bounds; ``index[name]`` the
    positions of a variable in ``w`` and ``rows[name]`` those of a named constraint in ``g``,
    each ``(stages it occurs in, size)``; ``structure`` fatrop's (None for other solvers);
    ``options`` as given to ``nlpsol``; ``build_time`` [s] (assembly and ``nlpsol``)."""

    name: str
    solver_name: str
    solver: Any
    w: Any
    g: Any
    p: Any
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    index: dict[str, np.ndarray]
    rows: dict[str, np.ndarray]
    structure: dict[str, Any] | None
    options: dict[str, Any] = field(repr=False)
    build_time: float = 0.0

    @cached_property
    def nw(self) -> int:
        return int(self.w.numel())

    @cached_property
    def ng(self) -> int:
        return int(self.g.numel())

    @cached_property
    def _np(self) -> int:
        return int(self.p.numel())

    @cached_property
    def _buffer(self) -> NumericFunction:
        """The solver on preallocated inputs and outputs, the constant bounds written once."""
        buffer = NumericFunction(self.solver)
        for i, bound in ((2, self.lbx), (3, self.ubx), (4, self.lbg), (5, self.ubg)):
            buffer.args[i][:] = bound
        return buffer

    @cached_property
    def _bounds(self) -> tuple[Any, Any, Any, Any]:
        """``lbx``, ``ubx``, ``lbg``, ``ubg`` as CasADi DMs, converted once: CasADi converts a numpy
        array element by element, ~40 µs for 300 entries, on every call otherwise."""
        return tuple(ca.DM(_column(b)) for b in (self.lbx, self.ubx, self.lbg, self.ubg))

    def function(self, name: str, *outputs: Any) -> Any:
        """A CasADi Function of ``(w, p)`` evaluating ``outputs``."""
        return ca.Function(name, [self.w, self.p], list(outputs))

    def call(self, w0: np.ndarray, p: np.ndarray, *, ubg: np.ndarray | None = None,
             lam_g: np.ndarray | None = None, lam_x: np.ndarray | None = None) -> SolverCall:
        """Solve from the primal guess ``w0`` ``(nw,)`` (and dual guesses ``(ng,)``, ``(nw,)``)
        with parameters ``p``; ``ubg`` replaces the constraints' upper bounds. Wrong sizes are a
        ``ValueError``; a solver failure is reported in the result (see :func:`call_solver`)."""
        for what, value, size in (("w0", w0, self.nw), ("p", p, self._np), ("ubg", ubg, self.ng),
                                  ("lam_g", lam_g, self.ng), ("lam_x", lam_x, self.nw)):
            if value is not None and np.shape(value) != (size,):
                raise ValueError(f"{self.name}: {what} must have shape ({size},), got {np.shape(value)}")
        buffer = self._buffer
        if buffer.lock.acquire(blocking=False):  # the usual case (see NumericFunction)
            try:
                args = buffer.args
                args[0][:], args[1][:] = w0, p  # x0, p (lbx, ubx, lbg were written once)
                args[5][:] = self.ubg if ubg is None else ubg
                args[6][:] = 0.0 if lam_x is None else lam_x
                args[7][:] = 0.0 if lam_g is None else lam_g
                return call_buffer(buffer)
            finally:
                buffer.lock.release()
        lbx, ubx, lbg, ubg_dm = self._bounds  # called concurrently: the converting call
        if ubg is not None:  # only the entries that differ from the built bounds are sent
            changed = np.flatnonzero(np.asarray(ubg, float) != self.ubg)
            if changed.size:
                ubg_dm = ca.DM(ubg_dm)
                ubg_dm[changed.tolist()] = _column(np.asarray(ubg, float)[changed])
        return call_solver(self.solver, w0, p, lbx, ubx, lbg, ubg_dm, lam_g, lam_x)

    def infeasibility(self, w: np.ndarray, p: np.ndarray, ubg: np.ndarray | None = None) -> float:
        """Largest violation of the constraints (upper bounds ``ubg`` if given) and of the
        variable bounds at ``w``."""
        ubg = self.ubg if ubg is None else ubg
        g = _numpy(self._g_fn(_column(w), _column(p)))
        viol = max(float(np.max(self.lbg - g, initial=0.0)), float(np.max(g - ubg, initial=0.0)))
        return max(viol, float(np.max(self.lbx - w, initial=0.0)), float(np.max(w - self.ubx, initial=0.0)))

    @cached_property
    def _g_fn(self) -> Any:
        return self.function("g", self.g)


@dataclass
class SolverCall:
    """One call of a CasADi ``nlpsol``: ``sol`` its outputs (None if the solver raised),
    ``stats`` its statistics, ``time`` the wall time of the call [s], ``status`` the return
    status in words (fatrop's numeric codes translated; ``"error: ..."`` if it raised)."""

    sol: dict[str, Any] | None
    stats: dict[str, Any]
    time: float
    status: str


def call_buffer(buffer: NumericFunction) -> SolverCall:
    """Evaluate a solver's :class:`NumericFunction` whose inputs (x0, p, lbx, ubx, lbg, ubg,
    lam_x0, lam_g0) are already written (the caller holds its lock), without any conversion: the
    same solution and statistics as :func:`call_solver`, about 0.2 ms less per call here; a
    failure is reported in the result, never raised."""
    t0 = time.perf_counter()
    try:
        failed = buffer.evaluate()
        stats = buffer.stats()
    except RuntimeError as err:
        return SolverCall(None, {}, time.perf_counter() - t0, f"error: {err}")
    elapsed = time.perf_counter() - t0
    if failed:
        return SolverCall(None, {}, elapsed, "error: evaluation failed")
    res = buffer.res
    sol = {"f": float(res[1][0]), "x": res[0].copy(), "lam_g": res[4].copy(), "lam_x": res[3].copy()}
    return SolverCall(sol, stats, elapsed, _status(stats))


def call_solver(solver: Any, w0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                lbg: np.ndarray, ubg: np.ndarray, lam_g: np.ndarray | None = None,
                lam_x: np.ndarray | None = None) -> SolverCall:
    """Call ``solver`` from the primal guess ``w0`` (and dual guesses, if given) with parameters
    ``p`` and bounds (numpy arrays or CasADi DMs); a solver failure (CasADi's ``RuntimeError``)
    is reported in the result, never raised. ``sol`` holds ``x``, ``lam_g``, ``lam_x`` as numpy
    arrays and ``f`` as a float. numpy arrays go in as columns: CasADi converts a 1-D array
    about twice as slowly (:func:`call_buffer` avoids the conversions)."""
    args = dict(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if lam_g is not None:
        args["lam_g0"] = lam_g
    if lam_x is not None:
        args["lam_x0"] = lam_x
    args = {k: _column(v) if isinstance(v, np.ndarray) else v for k, v in args.items()}
    t0 = time.perf_counter()
    try:
        out = solver(**args)
        stats = solver.stats()
    except RuntimeError as err:  # a solver failure is a result, not an exception
        return SolverCall(None, {}, time.perf_counter() - t0, f"error: {err}")
    elapsed = time.perf_counter() - t0
    sol = {"f": float(out["f"]), **{k: _numpy(out[k]) for k in ("x", "lam_g", "lam_x")}}  # what the planners read
    return SolverCall(sol, stats, elapsed, _status(stats))


def _status(stats: Mapping[str, Any]) -> str:
    """A solver's return status in words (fatrop reports a number: say what it means)."""
    status = str(stats.get("return_status", ""))
    if status.lstrip("-").isdigit():
        status = "Solve_Succeeded" if stats.get("success") else f"fatrop_status_{status}"
    return status


class NumericFunction:
    """A CasADi Function evaluated on preallocated numpy arrays (CasADi's ``FunctionBuffer``):
    no conversion of inputs or outputs, about 1 µs of overhead instead of 40-50 µs for the
    planners' small functions. ``args[i]`` / ``res[i]`` are the flat (column-major) arrays of
    input / output ``i``; every input and output must be dense. One evaluation at a time: a
    caller takes ``lock`` (without blocking; if it is held, e.g. by another thread, the caller
    calls ``fn`` the usual way). Calling it, ``f(*inputs)``, returns copies of the outputs."""

    def __init__(self, fn: Any):
        for i in range(fn.n_in()):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"{fn.name()}: input {fn.name_in(i)!r} is not dense")
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"{fn.name()}: output {fn.name_out(i)!r} is not dense")
        self.fn = fn
        self._buffer, self._eval = fn.buffer()
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buffer.set_res(i, memoryview(r))
        self.lock = threading.Lock()

    def evaluate(self) -> int:
        """Evaluate on ``args`` into ``res``; CasADi's return flag (0: success)."""
        self._eval()
        return int(self._buffer.ret())

    def stats(self) -> dict[str, Any]:
        """The statistics of the last evaluation (e.g. a solver's)."""
        return self._buffer.stats()

    def __call__(self, *inputs: Any) -> list[np.ndarray]:
        if not self.lock.acquire(blocking=False):
            return [_numpy(out) for out in self.fn.call([_column(a) for a in inputs])]
        try:
            for a, value in zip(self.args, inputs):
                a[:] = np.ravel(value)
            if self.evaluate():
                raise RuntimeError(f"{self.fn.name()}: evaluation failed")
            return [r.copy() for r in self.res]
        finally:
            self.lock.release()


# -- helpers -----------------------------------------------------------------------------------


@dataclass
class _Block:
    """Named rows (variables or constraints) with their bounds, ``size`` entries each."""

    name: str
    expr: Any
    low: list[float]
    high: list[float]

    @classmethod
    def of(cls, name: str, expr: Any, low: Any, high: Any) -> _Block:
        size = int(expr.numel())
        return cls(name, expr, _bound(low, size), _bound(high, size))

    @property
    def size(self) -> int:
        return len(self.low)


def _column(a: Any) -> np.ndarray:
    """A numpy array as a float column ``(n, 1)`` (CasADi's fastest numpy input)."""
    return np.asarray(a, float).reshape(-1, 1)


def _numpy(dm: Any) -> np.ndarray:
    """A dense CasADi DM (or anything array-like) as a flat numpy array, column-major."""
    return np.array(dm.nonzeros()) if isinstance(dm, ca.DM) and dm.is_dense() else np.asarray(dm, float).ravel(order="F")


def _bound(value: Any, size: int) -> list[float]:
    """A bound of ``size`` entries from a scalar or an array, as a list (the fastest to build)."""
    if isinstance(value, (int, float)):
        return [float(value)] * size
    bound = np.asarray(value, float)
    return (bound if bound.shape == (size,) else np.broadcast_to(bound, (size,))).tolist()


def _stack(blocks: list[_Block]) -> Any:
    return ca.vertcat(*[b.expr for b in blocks]) if blocks else ca.SX(0, 1)


def _concat(bounds: list[list[float]]) -> np.ndarray:
    return np.fromiter(itertools.chain.from_iterable(bounds), float)


def _index(blocks: list[_Block]) -> dict[str, np.ndarray]:
    """Name -> positions ``(occurrences, size)`` of the named blocks in their stacking order."""
    positions: dict[str, list[np.ndarray]] = {}
    offset = 0
    for b in blocks:
        if b.name:
            positions.setdefault(b.name, []).append(np.arange(offset, offset + b.size))
        offset += b.size
    return {name: np.stack(rows) for name, rows in positions.items()}


def _nlpsol(name: str, plugin: str, nlp: dict[str, Any], opts: dict[str, Any]) -> Any:
    """``ca.nlpsol``, with options CasADi rejects reported as a ``ValueError`` naming them. With
    :func:`jit_options`, built in the cache's source folder (CasADi writes the generated C
    source to the working folder)."""
    jit = bool(opts.get("jit")) and "directory" not in opts.get("jit_options", {})
    try:
        if not jit:
            return ca.nlpsol(name, plugin, nlp, opts)
        import tempfile

        with tempfile.TemporaryDirectory(prefix="goop_jit_") as folder, contextlib.chdir(folder):
            jit_opts = {**opts["jit_options"], "directory": folder + os.sep}
            return ca.nlpsol(name, plugin, nlp, {**opts, "jit_options": jit_opts})  # the library stays loaded
    except RuntimeError as err:
        first = next((line for line in str(err).splitlines() if "option" in line.lower()), str(err).splitlines()[0])
        raise ValueError(f"solver {plugin!r} rejected the options {sorted(opts)}: {first.strip()}") from None

"""simulate() and simulate_batch(): compiled integration of a StateSpace, and Trajectory.

The model's C code (see numeric/codegen.py) is generated once per model, events and input
signal shapes, compiled once per distinct source (cached on disk), and the whole
integration loop runs in C: no Python call per step except for inputs given as Python
functions. Methods: "RK45" (Dormand-Prince 5(4)), "DOP853" (8(5,3)), "Radau" (Radau IIA
order 5, analytic Jacobian), "auto" (Radau when the Jacobian at x0 is stiff over the span,
else Dormand-Prince 5(4), which hands over to Radau if it detects stiffness on the way).
"""

from __future__ import annotations

import ctypes
import os
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import sympy as sp

from .errors import ModelError, ParameterError
from .events import Event, EventRecord
from .numeric import build, codegen
from .signals import _Callable, as_signal

METHODS = {"auto": 0, "rk45": 1, "dopri5": 1, "dop853": 2, "radau": 3}
_STATUS = {-1: "step size underflow", -2: "NaN or Inf from the model", -3: "too many steps",
           -4: "Zeno behaviour", -5: "singular mass matrix", -6: "input callback failed"}


class SimulationError(RuntimeError):
    """A simulation stopped early; ``result`` holds the trajectory computed until then."""

    def __init__(self, message: str, result: Trajectory):
        super().__init__(message)
        self.result = result


class Trajectory:
    """A simulated response: ``t``, ``states`` (len(t) x nx), and lookup by name.

    ``res["theta"]`` or ``res[theta]`` is a state, ``res["x"]`` an output, ``res["tau"]`` an
    input; ``res.events`` lists event occurrences, ``res.switches`` the crossings of
    switching surfaces, ``res.stats`` the work done.
    """

    def __init__(self, t, states, state_names, states_sym, outputs, output_names, inputs,
                 input_names, events, switches, stats, status="ok", message=""):
        self.t = t
        self.states = states
        self.state_names = list(state_names)
        self._state_syms = list(states_sym)
        self._outputs = outputs
        self.output_names = list(output_names)
        self._inputs = inputs
        self.input_names = list(input_names)
        self.events = events
        self.switches = switches
        self.stats = stats
        self.status = status
        self.message = message

    def _column(self, key):
        if isinstance(key, str):
            if key in self.state_names:
                return self.states[..., self.state_names.index(key)]
            if key in self.output_names:
                return self._outputs[..., self.output_names.index(key)]
            if key in self.input_names:
                return self._inputs[..., self.input_names.index(key)]
        else:
            key = sp.sympify(key)
            for k, s in enumerate(self._state_syms):
                if s == key:
                    return self.states[..., k]
            if isinstance(key, sp.Symbol) and key.name in self.input_names:
                return self._inputs[..., self.input_names.index(key.name)]
        names = ", ".join(self.state_names + [n for n in self.output_names
                                              if n not in self.state_names] + self.input_names)
        raise KeyError(f"{key!r} is not a state, output or input of this result; it has {names}")

    def __getitem__(self, key):
        return self._column(key)

    def to_pandas(self):
        """A DataFrame indexed by t with a column per state, output and input."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - optional dependency
            raise ImportError("to_pandas() needs pandas: pip install pandas") from exc
        cols = {n: self.states[:, k] for k, n in enumerate(self.state_names)}
        for k, n in enumerate(self.output_names):
            cols.setdefault(n, self._outputs[:, k])
        for k, n in enumerate(self.input_names):
            cols.setdefault(n, self._inputs[:, k])
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))

    def plot(self, phase=None, ax=None):
        """States and outputs against time, or a phase portrait ``phase=(a, b)``."""
        from .report.plots import plot_trajectory

        return plot_trajectory(self, phase=phase, ax=ax)

    def __repr__(self) -> str:
        return (f"<Trajectory {len(self.t)} points, t in [{self.t[0]:g}, {self.t[-1]:g}], "
                f"states {', '.join(self.state_names)}; {self.status}>")


class BatchTrajectory:
    """Results of a batch: ``res[name]`` has shape (batch, len(t))."""

    def __init__(self, t, states, state_names, states_sym, outputs, output_names, inputs,
                 input_names, status, stats):
        self.t = t
        self.states = states
        self._inner = Trajectory(t, states, state_names, states_sym, outputs, output_names,
                                 inputs, input_names, [], [], stats)
        self.status = status
        self.stats = stats

    def __getitem__(self, key):
        return self._inner[key]

    def __len__(self) -> int:
        return self.states.shape[0]


# -------------------------------------------------------------------------------- set-up --
class _Prepared:
    """Everything fixed by (model, events, signal shapes): compiled code and the layout."""

    def __init__(self, model, events, signals):
        t0 = time.perf_counter()
        self.code = codegen.generate(model, events, signals)
        self.lib, self.cached = build.load(self.code.source, self.code.jacobian_source,
                                           self.code.abi)
        self.parameter_names = [p.name for p in self.code.parameters]
        self.compile_time = time.perf_counter() - t0


def _prepared(model, events, signals) -> _Prepared:
    key = (tuple(ev.key() for ev in events),
           codegen.signal_structure(signals, len(model.inputs)))
    memo = model.__dict__.setdefault("_compiled", {})
    if key not in memo:
        memo[key] = _Prepared(model, events, signals)
    return memo[key]


def _span(t_span) -> tuple[float, float]:
    if isinstance(t_span, Sequence | np.ndarray):
        if len(t_span) != 2:
            raise ModelError("t_span is t_end or (t0, t_end)")
        t0, t1 = float(t_span[0]), float(t_span[1])
    else:
        t0, t1 = 0.0, float(t_span)
    if not t1 > t0:
        raise ModelError(f"the end time {t1} must come after the start time {t0}")
    return t0, t1


def _signals(model, inputs) -> dict:
    inputs = dict(inputs or {})
    out = {}
    for key, value in inputs.items():
        out[model._input_index(key)] = as_signal(value)
    missing = [u.name for j, u in enumerate(model.inputs) if j not in out]
    if missing:
        raise ModelError(
            f"inputs= gives no signal for {', '.join(missing)}: pass one for each input "
            f"(0 for none), e.g. inputs={{{missing[0]}: ds.signals.step(1.0, at=0.5)}}"
        )
    return out


def _key_name(key) -> str:
    if isinstance(key, str):
        return key
    return key.name if hasattr(key, "name") else str(key)


def _params_vector(model, params, prepared, batch: int | None = None) -> np.ndarray:
    """Parameter values in the compiled order; unknown or missing names are errors."""
    by_name = {}
    for key, value in (params or {}).items():
        by_name[_key_name(key)] = value
    known = prepared.parameter_names
    if len(by_name) != len(known) or any(n not in by_name for n in known):
        unknown = sorted(set(by_name) - set(known))
        if unknown:
            raise ParameterError(
                f"params gives a value for {unknown[0]!r}, which is not a parameter of this "
                f"model; its parameters are {', '.join(known) or 'none'}"
            )
        missing = [n for n in known if n not in by_name]
        raise ParameterError(
            f"numeric values are needed for parameter(s) {', '.join(missing)}: pass "
            "params={...} with a value for each"
        )
    if batch is None:  # simulate() hands array values to simulate_batch before this
        return np.array([float(by_name[n]) for n in known] or [0.0])
    if not known:
        return np.zeros((batch, 1))
    cols = [np.broadcast_to(np.asarray(by_name[n], dtype=float), (batch,)) for n in known]
    return np.ascontiguousarray(np.stack(cols, axis=1))


def _x0_vector(model, x0, batch: int | None = None) -> np.ndarray:
    """Initial states in model order; every state needs a value."""
    index = model._key_index()
    given = {}
    for key, value in dict(x0 or {}).items():
        k = index.get(key)
        if k is None:
            k = model._state_index(key, "x0")  # raises with the user's names
        given[k] = value
    missing = [model.state_names[k] for k in range(len(model.states)) if k not in given]
    if missing:
        raise ModelError(
            f"x0 gives no initial value for state(s) {', '.join(missing)}: every state needs "
            "one (keys may be the coordinate, its velocity or the state name)"
        )
    if batch is None:  # simulate() hands array values to simulate_batch before this
        return np.array([float(given[k]) for k in range(len(model.states))])
    cols = [np.asarray(given[k], dtype=float) for k in range(len(model.states))]
    return np.stack([np.broadcast_to(c, (batch,)) for c in cols], axis=1)


def _callback(signals) -> tuple[object, object]:
    calls = {j: s.fn for j, s in signals.items() if isinstance(s, _Callable)}
    if not calls:
        return None, None
    errors: list = []

    def cb(k, t):
        try:
            return float(calls[k](t))
        except Exception as exc:  # noqa: BLE001 - reported after the run, never lost
            errors.append((t, exc))
            return float("nan")

    fn = build.INPUT_CB(cb)
    return fn, errors


def _method_code(model, method: str, prepared, x0, p, sp_arr, cb, t0, t1) -> int:
    name = method.lower()
    if name not in METHODS:
        raise ModelError(f"method {method!r} is not known; use one of auto, RK45, DOP853, Radau")
    code = METHODS[name]
    if code != 0:
        return code
    nx = len(x0)
    f = np.zeros(nx)
    J = np.zeros(nx * nx)
    st = prepared.lib.dynsim_rhs(t0, _ptr(x0), _ptr(p), _ptr(sp_arr), _cb_ptr(cb), _ptr(f),
                                 _ptr(J))
    if st != 0 or nx == 0:
        return 0
    lam = np.linalg.eigvals(J.reshape(nx, nx))
    fast = float(np.max(-lam.real)) if lam.size else 0.0
    span = t1 - t0
    nonzero = np.abs(lam)[np.abs(lam) > 0]
    slow = max(float(np.min(nonzero)) if nonzero.size else 0.0, 1.0 / span)
    return 3 if fast * span > 1e4 and fast > 1e3 * slow else 0


def _cb_ptr(cb):
    return ctypes.cast(cb, ctypes.c_void_p) if cb is not None else None


def _ptr(a: np.ndarray) -> int:
    """The address of a C-contiguous array, as the compiled functions take it."""
    return a.ctypes.data


def _breaks(signals, t0, t1) -> np.ndarray:
    pts = sorted({b for s in signals.values() for b in s.breakpoints(t0, t1)})
    return np.asarray(pts if pts else [np.inf], dtype=float)


# -------------------------------------------------------------------------------- run ----
def simulate(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
             params: Mapping | None = None, rtol: float = 1e-6, atol: float = 1e-9,
             method: str = "auto", t_eval=None, events: Sequence[Event] | None = None,
             max_steps: int = 1_000_000, first_step: float | None = None,
             max_step: float | None = None) -> Trajectory:
    """Integrate ``model`` from t0 to t_end (``t_span`` = t_end or (t0, t_end)).

    x0: a value for every state (keys: coordinate, velocity or state name); inputs: a
    signal per input (number, ds.signals signal or function of t); params: a number for
    every parameter. Without ``t_eval`` every accepted step is returned (with both sides of
    each event); with it, the dense output at those times. A failure raises
    SimulationError carrying the trajectory computed before it. Arrays among the x0 or
    params values run a batch instead (see :func:`simulate_batch`).
    """
    if any(np.ndim(v) > 0 for v in [*dict(x0 or {}).values(), *dict(params or {}).values()]):
        if events:
            raise ModelError("events are not supported in a batch: simulate members one by one")
        return simulate_batch(model, t_span, x0=x0, inputs=inputs, params=params,
                              t_eval=t_eval, rtol=rtol, atol=atol, method=method,
                              max_steps=max_steps)
    t_start = time.perf_counter()
    t0, t1 = _span(t_span)
    events = list(events or [])
    signals = _signals(model, inputs)
    prep = _prepared(model, events, signals)
    p = _params_vector(model, params, prep)
    x = _x0_vector(model, x0)
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    cb, cb_errors = _callback(signals)
    m_code = _method_code(model, method, prep, x, p, sp_arr, cb, t0, t1)
    te = None if t_eval is None else np.ascontiguousarray(np.asarray(t_eval, dtype=float))
    if te is not None and (np.any(np.diff(te) < 0) or te[0] < t0 or te[-1] > t1):
        raise ModelError("t_eval must be increasing and inside the time span")
    run, keep = _run_struct(prep, model, events, signals, p, sp_arr, cb, m_code, rtol, atol,
                            te, max_steps, first_step, max_step, t0, t1, record=te is None)
    t_int = time.perf_counter()
    xw = x.copy()
    prep.lib.dynsim_simulate(ctypes.byref(run), t0, t1, _ptr(xw))
    t_done = time.perf_counter()
    try:
        result = _collect(run, keep, prep, model, events, te, x, t0, cb)
        message = _failure_message(run, model) if run.status < 0 else ""
    finally:
        prep.lib.dynsim_free(ctypes.byref(run))
    result.stats.update({
        "compile_time": prep.compile_time, "compile_cached": prep.cached,
        "integration_time": t_done - t_int, "wall_time": time.perf_counter() - t_start,
    })
    if cb_errors:
        t_err, exc = cb_errors[0]
        raise SimulationError(f"the input function raised {exc!r} at t = {t_err:g}", result) \
            from exc
    if run.status < 0:
        result.message = message
        raise SimulationError(message, result)
    return result


def _run_struct(prep, model, events, signals, p, sp_arr, cb, m_code, rtol, atol, te, max_steps,
                first_step, max_step, t0, t1, record):
    nx = len(model.states)
    breaks = _breaks(signals, t0, t1)
    ev_dir = np.array([ev.direction for ev in events] or [0], dtype=np.int32)
    ev_term = np.array([int(ev.terminal) for ev in events] or [0], dtype=np.int32)
    x_fail = np.zeros(max(nx, 1))
    n_eval = 0 if te is None else te.size
    x_eval = np.zeros((max(n_eval, 1), max(nx, 1)))
    te_arr = te if te is not None else np.zeros(1)
    if rtol <= 0 or atol <= 0:
        raise ModelError("rtol and atol must be positive")
    run = build.Run()
    run.method = m_code
    run.rtol, run.atol = float(rtol), float(atol)
    run.h0 = float(first_step or 0.0)
    run.hmax = float(max_step or 0.0)
    run.max_steps = int(max_steps)
    run.t_eval, run.n_eval, run.x_eval = te_arr.ctypes.data, n_eval, x_eval.ctypes.data
    run.breaks = breaks.ctypes.data
    run.n_breaks = int(np.sum(np.isfinite(breaks)))
    run.p, run.sp = p.ctypes.data, sp_arr.ctypes.data
    run.cb = _cb_ptr(cb)
    run.ev_dir, run.ev_terminal = ev_dir.ctypes.data, ev_term.ctypes.data
    run.record_steps = int(record)
    run.x_fail = x_fail.ctypes.data
    keep = dict(breaks=breaks, ev_dir=ev_dir, ev_term=ev_term, x_fail=x_fail, x_eval=x_eval,
                te=te_arr, p=p, sp=sp_arr, cb=cb)
    return run, keep


def _collect(run, keep, prep, model, events, te, x0, t0, cb) -> Trajectory:
    nx = len(model.states)
    if te is None:
        n = run.n_rec
        t = np.ctypeslib.as_array(run.ts, shape=(n,)).copy() if n else np.array([t0])
        xs = (np.ctypeslib.as_array(run.xs, shape=(n * nx,)).reshape(n, nx).copy()
              if n and nx else np.tile(x0, (1, 1)))
        if run.status < 0 and n and run.t_fail > t[-1]:
            t = np.append(t, run.t_fail)
            xs = np.vstack([xs, keep["x_fail"][:nx]])
    else:
        n = run.n_eval_done
        t = te[:n].copy()
        xs = keep["x_eval"][:n, :nx].copy()
    ny, nu = prep.code.ny, prep.code.nu
    us = np.zeros((len(t), max(nu, 1)))
    ys = np.zeros((len(t), max(ny, 1)))
    if len(t):
        xs_c = np.ascontiguousarray(xs if nx else np.zeros((len(t), 1)))
        prep.lib.dynsim_signals(len(t), _ptr(np.ascontiguousarray(t)), _ptr(xs_c),
                                _ptr(keep["p"]), _ptr(keep["sp"]), _cb_ptr(cb), _ptr(us),
                                _ptr(ys))
    names = model.state_names
    ev_list, switches = [], []
    for k in range(run.n_ev):
        idx = run.ev_k[k]
        xb = np.ctypeslib.as_array(run.ev_xb, shape=(run.n_ev * nx,))[k * nx:(k + 1) * nx]
        xa = np.ctypeslib.as_array(run.ev_xa, shape=(run.n_ev * nx,))[k * nx:(k + 1) * nx]
        before = dict(zip(names, map(float, xb)))
        after = dict(zip(names, map(float, xa)))
        if idx < prep.code.ng:
            switches.append(EventRecord(run.ev_t[k], prep.code.surfaces[idx], before, after))
        else:
            ev_list.append(EventRecord(run.ev_t[k], events[idx - prep.code.ng], before, after))
    status = {0: "ok", 1: "terminal event"}.get(run.status, _STATUS.get(run.status, "failed"))
    stats = {"steps": run.nsteps, "rejected_steps": run.nrej, "rhs_evaluations": run.nfev,
             "jacobian_evaluations": run.njev, "lu_decompositions": run.nlu,
             "method": {1: "RK45", 2: "DOP853", 3: "Radau"}[max(run.method_used, 1)]}
    if np.isfinite(run.t_switch):
        stats["switched_to_radau_at"] = run.t_switch
    return Trajectory(t, xs, names, model.states, ys[:, :ny], model.output_names, us[:, :nu],
                      [u.name for u in model.inputs], ev_list, switches, stats, status=status)


def _failure_message(run, model) -> str:
    xf = np.ctypeslib.as_array(ctypes.cast(run.x_fail, ctypes.POINTER(ctypes.c_double)),
                               shape=(max(len(model.states), 1),))[:len(model.states)]
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names, xf))
    t = run.t_fail
    if run.status == -1:
        if run.saw_nonfinite:
            hint = ("the right-hand side gave NaN or Inf on the way (a square root or "
                    "logarithm of a negative number, a division by zero?)")
        elif xf.size and np.max(np.abs(xf)) > 1e10:
            hint = "the state grows without bound there (a finite-time blow-up?)"
        else:
            hint = ("the model may be stiff (try method='Radau'), have a discontinuity that "
                    "no event marks, or a singular mass matrix there")
        return f"the step size fell below the smallest resolvable at t = {t:.10g} ({at}): {hint}"
    if run.status == -2:
        return (f"the model returned NaN or Inf at t = {t:.10g} ({at}): check the initial "
                "state and parameters (a square root of a negative number, a division by zero?)")
    if run.status == -3:
        return f"more than max_steps steps were needed by t = {t:.10g} ({at}): raise max_steps"
    if run.status == -4:
        return (f"events accumulate at t = {t:.10g} with shrinking intervals (Zeno behaviour, "
                f"{run.n_ev} events): stopped there ({at}); a bouncing ball that comes to rest "
                "needs a terminal event or a threshold on its speed")
    if run.status == -5:
        return (f"the mass matrix became singular at t = {t:.10g} ({at}): a coordinate lost "
                "its inertia there (a singular configuration)")
    return f"the simulation failed at t = {t:.10g} ({at})"


def simulate_batch(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
                   params: Mapping | None = None, t_eval=None, rtol: float = 1e-6,
                   atol: float = 1e-9, method: str = "auto", max_steps: int = 1_000_000,
                   workers: int | None = None) -> BatchTrajectory:
    """One simulation per row: x0 and params entries may be arrays (broadcast together) or
    scalars (shared). Each member keeps its own step size; all share t_eval (201 points by
    default). Members run in parallel threads (the C loop releases the GIL)."""
    t_start = time.perf_counter()
    t0, t1 = _span(t_span)
    signals = _signals(model, inputs)
    prep = _prepared(model, [], signals)
    sizes = [np.size(v) for v in list(dict(x0 or {}).values()) + list(dict(params or {}).values())
             if np.ndim(v) > 0]
    batch = int(np.broadcast_shapes(*[(s,) for s in sizes])[0]) if sizes else 1
    P = _params_vector(model, params, prep, batch)
    X = _x0_vector(model, x0, batch)
    te = np.linspace(t0, t1, 201) if t_eval is None else np.asarray(t_eval, dtype=float)
    te = np.ascontiguousarray(te)
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    cb, _ = _callback(signals)
    nx = len(model.states)
    out = np.zeros((batch, te.size, max(nx, 1)))
    status = np.zeros(batch, dtype=np.int32)
    steps = np.zeros(batch, dtype=np.int64)
    m_code = _method_code(model, method, prep, np.ascontiguousarray(X[0]),
                          np.ascontiguousarray(P[0]), sp_arr, cb, t0, t1)
    run, keep = _run_struct(prep, model, [], signals, np.ascontiguousarray(P[0]), sp_arr, cb,
                            m_code, rtol, atol, te, max_steps, None, None, t0, t1, record=False)
    X = np.ascontiguousarray(X, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)

    def work(rows):
        if rows.size == 0:
            return
        lo = int(rows[0])
        prep.lib.dynsim_batch(
            ctypes.byref(run), rows.size, t0, t1, _ptr(X[lo:]), _ptr(P[lo:]), P.shape[1],
            _ptr(out[lo:]), status[lo:].ctypes.data,
            steps[lo:].ctypes.data)

    n_workers = workers or min(os.cpu_count() or 1, batch)
    chunks = np.array_split(np.arange(batch), n_workers)
    t_int = time.perf_counter()
    with ThreadPoolExecutor(n_workers) as pool:
        list(pool.map(work, chunks))
    t_done = time.perf_counter()
    del keep
    ny, nu = prep.code.ny, prep.code.nu
    ys = np.zeros((batch, te.size, max(ny, 1)))
    us = np.zeros((batch, te.size, max(nu, 1)))
    for b in range(batch):
        xs_c = np.ascontiguousarray(out[b])
        yb, ub = np.zeros((te.size, max(ny, 1))), np.zeros((te.size, max(nu, 1)))
        prep.lib.dynsim_signals(te.size, _ptr(te), _ptr(xs_c), _ptr(np.ascontiguousarray(P[b])),
                                _ptr(sp_arr), _cb_ptr(cb), _ptr(ub), _ptr(yb))
        ys[b], us[b] = yb, ub
    stats = {"compile_time": prep.compile_time, "compile_cached": prep.cached,
             "integration_time": t_done - t_int, "wall_time": time.perf_counter() - t_start,
             "failed_members": int(np.sum(status < 0)), "steps": steps}
    return BatchTrajectory(te, out[:, :, :nx], model.state_names, model.states, ys[:, :, :ny],
                           model.output_names, us[:, :, :nu], [u.name for u in model.inputs],
                           status, stats)


__all__ = ["simulate", "simulate_batch", "Trajectory", "BatchTrajectory", "SimulationError"]

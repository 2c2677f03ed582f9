"""The compiled model of a run and the C structure its loop fills: the library (generated
once per model, events and signal shapes, built once per source), the input callback, the
signals' breakpoints, the run's arrays, and what is read back from the loop: the points,
the modes held at them, the inputs, outputs and rates there.
"""

from __future__ import annotations

import ctypes
import logging
import math
import re
import threading
import time

import numpy as np

from ..contract.model import assumption_rules
from ..core.errors import ModelError
from ..core.progress import stage
from ..core.signals import MAX_EDGES
from ..numeric import build, codegen, library
from ..numeric.status import Status
from .options import Options

logger = logging.getLogger("dynsim")


#: Under the automatic build, a model whose runs in the shared runtime have taken this much
#: C loop time (s) in this process is also built as its specialized unit, in a thread of
#: its own; its runs take that library once it is loaded: the same steps and digits (see
#: numeric/library.py), the loop 5-15 % faster on a small model. Below it the compile
#: (about 1 s) would cost more than it saves.
SPECIALIZE_AFTER = 2.0
#: ... and has fewer states than this: a large model's loop is its own functions', which
#: both builds run alike, and its specialized compile would take seconds more.
SPECIALIZE_UP_TO = 64
_SPECIALIZING = threading.Lock()


class _Prepared:
    """Everything fixed by (model, events, signal shapes): compiled code and the layout."""

    def __init__(self, model, events, signals, jacobian: bool = True):
        t0 = time.perf_counter()
        with stage(f"C generation for {len(model.states)} states"):
            self.code = codegen.generate(model, events, signals, jacobian=jacobian)
        self.build = library.build_kind()
        self.lib, self.cached = library.load_model(self.code, self.build)
        self.loop_time, self._specializing = 0.0, None
        self.parameter_names = [p.name for p in self.code.parameters]
        self.rules = [assumption_rules(p) for p in self.code.parameters]
        # the size of the mass-matrix block E_BB (0: x' = phi explicitly)
        self.mass_block = int(re.search(r"#define NB (\d+)", self.code.source).group(1))
        self.compile_time = time.perf_counter() - t0

    def ran(self, seconds: float) -> None:
        """Book ``seconds`` of C loop time; past SPECIALIZE_AFTER under the automatic build,
        build the specialized unit in the background (once) and switch to it when loaded.
        A run in progress keeps its library (both give the same results)."""
        with _SPECIALIZING:  # (batches book their time from several threads)
            self.loop_time += seconds
            if (self.build != "auto" or self._specializing is not None
                    or self.loop_time < SPECIALIZE_AFTER or self.code.nx >= SPECIALIZE_UP_TO):
                return
            self._specializing = threading.Thread(target=self._specialize, daemon=True,
                                                  name="dynsim-specialize")
        self._specializing.start()

    def _specialize(self) -> None:
        try:
            lib, _cached = library.load_model(self.code, "specialized")
        except Exception as exc:  # noqa: BLE001 (the shared build keeps running: no loss)
            logger.info("the specialized build of a model failed (%s: %s); its runs stay "
                        "in the shared runtime", type(exc).__name__, exc)
            return
        self.lib = lib


def _prepared(model, events, signals, jacobian: bool = True) -> _Prepared:
    """The compiled model; with ``jacobian=False`` (an explicit method) a model of
    ``codegen.LAZY_JACOBIAN_STATES`` states or more gets a library without the analytic
    Jacobian, unless one with it is already at hand (a smaller model's Jacobian costs
    little, and one library then serves every method)."""
    key = (tuple(ev.key() for ev in events),
           codegen.signal_structure(signals, len(model.inputs)), library.build_kind())
    memo = model.cache.setdefault("compiled", {})
    full = (jacobian or len(model.states) < codegen.LAZY_JACOBIAN_STATES
            or (*key, True) in memo)
    key = (*key, full)
    if key not in memo:
        memo[key] = _Prepared(model, events, signals, jacobian=full)
    return memo[key]


def _callback(model, signals) -> tuple[object, list | None]:
    calls = {j: s.callback for j, s in signals.items() if s.callback is not None}
    if not calls:
        return None, None
    errors: list = []
    names = [u.name for u in model.inputs]

    def cb(k, t):
        try:
            v = float(calls[k](t))
        except Exception as exc:  # noqa: BLE001 - reported after the run, never lost
            errors.append((t, f"the input function for {names[k]} raised {exc!r}", exc))
            return float("nan")
        if not math.isfinite(v):
            errors.append((t, f"the input function for {names[k]} returned {v}", None))
        return v

    return build.INPUT_CB(cb), errors


def _rate_of(prepared, p, sp_arr, cb, t: float, x) -> np.ndarray:
    """x' of the compiled model at (t, x) with the run's parameters and inputs (``cb``
    the run's input callback; NaN where the model cannot be evaluated): the field a
    phase portrait draws."""
    x = np.ascontiguousarray(x, dtype=float)
    f = np.zeros(len(x))
    st = prepared.lib.dynsim_rhs(float(t), _ptr(x), _ptr(p), _ptr(sp_arr), _cb_ptr(cb),
                                 _ptr(f), None)
    return f if st == Status.OK else np.full(len(x), np.nan)


def _cb_ptr(cb):
    return ctypes.cast(cb, ctypes.c_void_p) if cb is not None else None


def _ptr(a: np.ndarray) -> int:
    """The address of a C-contiguous array, as the compiled functions take it."""
    return a.ctypes.data


def _breaks(signals, t0, t1, max_steps: int) -> np.ndarray:
    """The signals' breakpoints in (t0, t1), sorted and unique ([inf] when there are none).
    Each ends a step, so more of them than max_steps is refused before the run."""
    if not signals:
        return np.array([np.inf])
    pts = np.unique(np.concatenate([np.asarray(s.breakpoints(t0, t1), dtype=float)
                                    for s in signals.values()] or [np.zeros(0)]))
    if pts.size > MAX_EDGES:
        raise ModelError(f"the input signals have {pts.size:,} edges in [{t0:g}, {t1:g}], "
                         f"more than {MAX_EDGES:,}: every edge ends an integration step")
    if pts.size >= max_steps:
        raise ModelError(f"the input signals have {pts.size:,} edges in [{t0:g}, {t1:g}], and "
                         f"every edge ends a step: raise max_steps (now {max_steps:,}) above "
                         "that")
    return np.ascontiguousarray(pts if pts.size else [np.inf], dtype=float)


#: steps per period of a periodic input that a switching surface or an event watches
WATCH_STEPS = 16


def _watching_step(code, signals: dict, opts: Options) -> float:
    """The largest step (0: unbounded) for a run whose switching surfaces or events depend
    on inputs: at most the given max_step and 1/WATCH_STEPS of each watched periodic
    input's period. Crossings are looked for at five points of each step (csrc/solvers.c,
    locate): a state that barely moves (a rectifier's capacitor, decaying while its
    diode blocks) lets the step outgrow the period of the sine that brings the diode on
    again, and a crossing and its return within one step are not seen."""
    h = opts.max_step or 0.0
    for j in code.watched_inputs:
        sig = signals.get(j)
        period = None if sig is None else sig.period_after(opts.t0)
        if period and math.isfinite(period):
            h = min(h, period / WATCH_STEPS) if h else period / WATCH_STEPS
    return h


def _run_struct(prep, model, events, opts: Options, p, sp_arr, cb, m_id, te, breaks, record,
                signals: dict | None = None):
    """The loop's Run struct and the arrays it points into (``keep``: alive while it runs).
    The run's own arrays (the failure state, the states and modes at t_eval, the stop
    flag, the events' directions) are views of one buffer, so that a short run pays one
    allocation and one address look-up for them."""
    nx, ng = len(model.states), prep.code.ng
    n_eval = 0 if te is None else te.size
    sizes = [max(nx, 1), max(n_eval, 1) * max(nx, 1), max(n_eval, 1) * max(_NW * ng, 1)]
    nev = max(len(events), 1)
    # doubles first, then the int32 flags (stop, directions, terminal): all aligned
    n_int = 1 + 2 * nev
    buf = np.zeros(sum(sizes) + (n_int + 1) // 2)
    base = _ptr(buf)
    x_fail = buf[:sizes[0]]
    x_eval = buf[sizes[0]:sizes[0] + sizes[1]].reshape(max(n_eval, 1), max(nx, 1))
    m_eval = buf[sizes[0] + sizes[1]:sum(sizes)].reshape(max(n_eval, 1), max(_NW * ng, 1))
    ints = buf[sum(sizes):].view(np.int32)[:n_int]
    stop, ev_dir, ev_term = ints[:1], ints[1:1 + nev], ints[1 + nev:]
    for k, ev in enumerate(events):
        ev_dir[k], ev_term[k] = ev.direction, int(ev.terminal)
    at = {"x_eval": base + 8 * sizes[0], "m_eval": base + 8 * (sizes[0] + sizes[1]),
          "ints": base + 8 * sum(sizes)}
    te_arr = te if te is not None and te.size else np.zeros(1)
    run = build.Run()
    run.method = m_id
    run.rtol, run.atol = opts.rtol, _ptr(opts.atol)
    run.h0 = opts.first_step or 0.0
    run.hmax = _watching_step(prep.code, signals or {}, opts)
    run.max_steps = opts.max_steps
    run.t_eval, run.n_eval, run.x_eval = _ptr(te_arr), n_eval, at["x_eval"]
    run.breaks = _ptr(breaks)
    run.n_breaks = int(np.sum(np.isfinite(breaks)))
    run.p, run.sp = _ptr(p), _ptr(sp_arr)
    run.cb = _cb_ptr(cb)
    run.ev_dir, run.ev_terminal = at["ints"] + 4, at["ints"] + 4 * (1 + nev)
    run.record_steps = int(record)
    run.x_fail = base
    run.stop = at["ints"]
    run.m_eval = at["m_eval"] if ng and n_eval else None
    keep = dict(breaks=breaks, ev_dir=ev_dir, ev_term=ev_term, x_fail=x_fail, x_eval=x_eval,
                m_eval=m_eval, buffer=buf,
                te=te_arr, p=p, sp=sp_arr, cb=cb, atol=opts.atol, stop=stop)
    return run, keep


_NW = codegen.MODE_WORD  # numbers per surface in the modes recorded at each point
_KIND = codegen.SurfaceKind


def _rates_at(prep, t, xs, ms, keep, cb, state_names, output_names) -> dict:
    """The rates along the flow at the run's points, {name: array}: each state's x' and
    each output's y' from the compiled model (``dynsim_rates``) with the modes held there,
    NaN where a point's rate is not the flow's own (a sliding point)."""
    nx, ny = len(state_names), len(output_names)
    n = len(t)
    fs, yrs = np.zeros((max(n, 1), max(nx, 1))), np.zeros((max(n, 1), max(ny, 1)))
    if n:
        args, _alive = _point_args(t, xs, ms, nx, keep, cb)
        prep.lib.dynsim_rates(*args, _ptr(fs), _ptr(yrs))
    rates = {name: fs[:n, k].copy() for k, name in enumerate(state_names)}
    rates.update({name: yrs[:n, k].copy() for k, name in enumerate(output_names)})
    return rates


def _surface_names(prep, model) -> list[str]:
    """The switching surfaces in the user's names (the generated code calls them x[i],
    u[j] and p[k])."""
    names = {"x": model.state_names, "u": [u.name for u in model.inputs],
             "p": prep.parameter_names}
    return [re.sub(r"\b([xup])\[(\d+)\]", lambda m: names[m.group(1)][int(m.group(2))], s)
            for s in prep.code.surfaces]


def _recorded_points(run, keep, te, x0, t0, nx: int, ng: int):
    """(t, xs, ms) read back from the loop: every recorded step (and the failure point,
    when the run stopped past the last one) without t_eval, the points of t_eval reached
    with it; ms the modes held at each point (NG each), which the outputs depend on (None
    without switching surfaces)."""
    ms = None
    if te is None:
        n = run.n_rec
        t = np.ctypeslib.as_array(run.ts, shape=(n,)).copy() if n else np.array([t0])
        xs = (np.ctypeslib.as_array(run.xs, shape=(n * nx,)).reshape(n, nx).copy()
              if n and nx else np.zeros((len(t), nx)) if not nx else np.tile(x0, (1, 1)))
        if ng and n:
            ms = np.ctypeslib.as_array(run.ms, shape=(n * _NW * ng,)).reshape(n, _NW * ng).copy()
        if Status(run.status).failed and n and run.t_fail > t[-1]:
            t = np.append(t, run.t_fail)
            xs = np.vstack([xs, keep["x_fail"][:nx]])
            if ms is not None:
                ms = np.vstack([ms, ms[-1:]])
    else:
        n = run.n_eval_done
        t = te[:n].copy()
        xs = keep["x_eval"][:n, :nx].copy()
        if ng:
            ms = keep["m_eval"][:n, :_NW * ng].copy()
    return t, xs, ms


def _signals_at(prep, keep, cb, t, xs, ms, nx: int):
    """(us, ys): the inputs and outputs of the compiled model at the points, with the
    modes held there (a column of zeros where there are none)."""
    ny, nu = prep.code.ny, prep.code.nu
    us = np.zeros((len(t), max(nu, 1)))
    ys = np.zeros((len(t), max(ny, 1)))
    if len(t):
        args, _alive = _point_args(t, xs, ms, nx, keep, cb)
        prep.lib.dynsim_signals(*args, _ptr(us), _ptr(ys))
    return us, ys


def _point_args(t, xs, ms, nx: int, keep, cb) -> tuple[tuple, list]:
    """(the leading arguments, the arrays they point into) of the C functions that evaluate
    the model at a run's points (dynsim_signals, dynsim_rates): the count, times, states,
    the modes held there (NULL without them), the run's parameters, signal numbers and
    input callback. The caller holds the arrays while the call runs: the contiguous copies
    exist only there."""
    n = len(t)
    t_c = np.ascontiguousarray(t, dtype=float)
    xs_c = np.ascontiguousarray(xs if nx else np.zeros((n, 1)))
    ms_c = None if ms is None or len(ms) != n else np.ascontiguousarray(ms)
    args = (n, _ptr(t_c), _ptr(xs_c), None if ms_c is None else _ptr(ms_c), _ptr(keep["p"]),
            _ptr(keep["sp"]), _cb_ptr(cb))
    return args, [t_c, xs_c, ms_c]

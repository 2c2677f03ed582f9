"""The members of a batch run together: their options (one t_eval for all, 201 points by
default), their initial states and parameters as arrays (one row per member, scalars
shared), the compiled loop over them in parallel threads (the C loop releases the GIL,
each chunk of members in one), and the batch's end: Ctrl-C, or the failed members named.
"""

from __future__ import annotations

import ctypes
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from ..contract.invariants import check_initial
from ..core.errors import ModelError, SimulationError, SimulationInterrupted
from ..core.progress import track
from ..numeric import build, codegen
from ..numeric.status import Status
from .compiled import _NW, _breaks, _callback, _cb_ptr, _ptr, _run_struct
from .interruption import _interruptibly
from .options import Options
from .values import (
    _batch_size,
    _check_conditions,
    _check_restitutions,
    _params_values,
    _x0_values,
)


def _batch_options(opts: Options, workers) -> Options:
    """The options of a batch: a single run's (validated), with t_eval of 201 points by
    default (the members share it), and ``workers`` a positive whole number or None."""
    if opts.t_eval is None:
        opts = replace(opts, t_eval=np.linspace(opts.t0, opts.t1, 201))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ModelError(f"workers must be a positive whole number or None, not {workers!r}")
    return opts


def _member_arrays(model, prep, x0, params, opts: Options) -> tuple[np.ndarray, np.ndarray]:
    """(X, P): the members' initial states and parameters, one row each (a scalar shared by
    every member), checked: the initial states against the model's constraints, the
    restitutions and the laws' conditions for every member."""
    x_vals = _x0_values(model, x0)
    p_vals = _params_values(model, params, prep)
    batch = _batch_size(model, x_vals, p_vals) or 1
    nx = len(model.states)
    X = np.ascontiguousarray(np.stack([np.broadcast_to(v, (batch,)) for v in x_vals], axis=1)
                             if nx else np.zeros((batch, 1)))
    P = np.ascontiguousarray(np.stack([np.broadcast_to(p_vals[n], (batch,))
                                       for n in prep.parameter_names], axis=1)
                             if prep.parameter_names else np.zeros((batch, 1)))
    check_initial(model, prep.code.parameters, X, P, opts.t0, opts.rtol)
    _check_restitutions(model, prep.parameter_names, P)
    _check_conditions(model, prep.parameter_names, P)
    return X, P


@dataclass
class _MemberRuns:
    """What the compiled loop gave for the members: states, outputs and inputs at t_eval
    (member, time, column), each member's status and steps (-1: not run), whether Ctrl-C
    stopped it, its time, and the run's signals and method (to run a member again)."""

    out: np.ndarray
    ys: np.ndarray
    us: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    interrupted: bool
    t_int: float
    t_done: float
    sp_arr: np.ndarray
    breaks: np.ndarray
    cb_errors: list | None
    m_id: int


def _run_members(prep, model, events, signals, opts: Options, X, P, workers,
                 progress) -> _MemberRuns:
    """Every member in the compiled loop, the members cut into one chunk per worker thread
    (each chunk computes its inputs and outputs in its own thread too)."""
    batch, nx = X.shape[0], len(model.states)
    te = opts.t_eval
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    breaks = _breaks(signals, opts.t0, opts.t1, opts.max_steps)
    cb, cb_errors = _callback(model, signals)
    out = np.zeros((batch, te.size, max(nx, 1)))
    status = np.zeros(batch, dtype=np.intc)
    steps = np.full(batch, -1, dtype=np.int64)  # -1 until the member has run (progress)
    m_id = opts.method.id
    run, keep = _run_struct(prep, model, events, opts, np.ascontiguousarray(P[0]), sp_arr, cb,
                            m_id, te, breaks, record=False, signals=signals)

    ng = prep.code.ng
    modes = np.zeros((batch, te.size, max(_NW * ng, 1)))
    ny, nu = prep.code.ny, prep.code.nu
    # outputs that are the states (the default) are not computed or stored a second time
    plain = _outputs_are_states(model) and nu == 0
    ys = out if plain else np.zeros((batch, te.size, max(ny, 1)))
    us = np.zeros((batch, te.size, max(nu, 1)))

    def work(rows):
        lo = int(rows[0])
        mine = build.Run.from_buffer_copy(run)  # each chunk writes its own members' modes
        mine.m_eval = modes[lo:].ctypes.data if ng else None
        prep.lib.dynsim_batch(
            ctypes.byref(mine), rows.size, opts.t0, opts.t1, _ptr(X[lo:]), _ptr(P[lo:]),
            P.shape[1], _ptr(out[lo:]), status[lo:].ctypes.data, steps[lo:].ctypes.data)
        if not plain:  # the chunk's inputs and outputs, in its own thread
            prep.lib.dynsim_signals_batch(
                rows.size, te.size, _ptr(te), _ptr(out[lo:]),
                _ptr(modes[lo:]) if ng else None, _ptr(P[lo:]), P.shape[1], _ptr(sp_arr),
                _cb_ptr(cb), _ptr(us[lo:]), _ptr(ys[lo:]))

    n_workers = workers or min(os.cpu_count() or 1, batch)
    chunks = [c for c in np.array_split(np.arange(batch), min(n_workers, batch)) if c.size]
    t_int = time.perf_counter()
    with (ThreadPoolExecutor(len(chunks)) as pool,
          track("simulate_batch", batch, lambda: np.count_nonzero(steps >= 0), unit="member",
                show=progress, integer=True)):
        interrupted = _interruptibly([lambda c=c: work(c) for c in chunks], keep["stop"],
                                     pool)
    t_done = time.perf_counter()
    prep.ran(t_done - t_int)
    return _MemberRuns(out=out, ys=ys, us=us, status=status, steps=steps,
                       interrupted=interrupted, t_int=t_int, t_done=t_done, sp_arr=sp_arr,
                       breaks=breaks, cb_errors=cb_errors, m_id=m_id)


def _raise_for_members(result, codes, interrupted: bool) -> None:
    """The batch's end: Ctrl-C raises SimulationInterrupted, failed members a
    SimulationError naming each (the first five, and how many more), with the result."""
    if interrupted or Status.INTERRUPTED in codes:
        raise SimulationInterrupted("the batch was interrupted (Ctrl-C): the result holds "
                                    "the members as far as they got", result)
    if result.failed:
        shown = "; ".join(f"member {b}: {result.messages[b]}" for b in result.failed[:5])
        more = f"; and {len(result.failed) - 5} more" if len(result.failed) > 5 else ""
        raise SimulationError(f"{len(result.failed)} of {len(codes)} batch members failed: "
                              f"{shown}{more}", result)


def _outputs_are_states(model) -> bool:
    """Whether the outputs are exactly the states, in order (y = x); once per model."""
    found = model.cache.get("outputs are states")
    if found is None:
        names = list(model.outputs)
        found = model.cache["outputs are states"] = names == list(model.state_names) and all(
            model.outputs[n] == x for n, x in zip(names, model.x))
    return found

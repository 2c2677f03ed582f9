"""Why a compiled run stopped, where, and what to do: one message per failing status (a
step size below the resolvable, NaN or Inf, too many steps, accumulating events, a
singular mass matrix, a sliding motion that cannot be decided, a state beyond a stop, no
consistent mode of a switched circuit), and the end of a run: Ctrl-C raises
SimulationInterrupted, a failure SimulationError, each with the result so far.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import sympy as sp

from ..contract.invariants import drift_note
from ..core.errors import SimulationError, SimulationInterrupted
from ..numeric.status import Status
from .compiled import _KIND, _cb_ptr, _ptr, _surface_names


def _finished(result, status, interrupted: bool, cb_errors, message: str,
              interrupted_message: str):
    """The end of one compiled run: Ctrl-C raises SimulationInterrupted, a failed input
    function or a failed run SimulationError (each with the result so far); else the
    result."""
    if interrupted or status is Status.INTERRUPTED:
        result.message = message or interrupted_message
        raise SimulationInterrupted(result.message, result)
    if cb_errors:
        t_err, text, exc = cb_errors[0]
        result.status, result.message = "input function failed", f"{text} at t = {t_err:g}"
        raise SimulationError(result.message, result) from exc
    if status.failed:
        result.message = message
        raise SimulationError(message, result)
    return result


def _rate_at_failure(prep, keep, cb, run, nx) -> float:
    """max |x'| where the run stopped (inf or NaN when it cannot be evaluated)."""
    x = np.ascontiguousarray(keep["x_fail"][:max(nx, 1)])
    f = np.zeros(max(nx, 1))
    st = prep.lib.dynsim_rhs(run.t_fail, _ptr(x), _ptr(keep["p"]), _ptr(keep["sp"]),
                             _cb_ptr(cb), _ptr(f), None)
    return float(np.max(np.abs(f[:nx]))) if st == Status.OK and nx else float("nan")


def _no_law_at_failure(prep, keep, cb, run, model) -> bool:
    """True when the model has no law where the run stopped: a Piecewise that is nan
    outside its conditions on purpose (a switched circuit's modes, joined.join_modes)."""
    if not any(sp.sympify(e).has(sp.nan) for e in model.phi):
        return False
    return not math.isfinite(_rate_at_failure(prep, keep, cb, run, len(model.states)))


def _no_mode_message(run, model) -> str:
    xf = np.ctypeslib.as_array(ctypes.cast(run.x_fail, ctypes.POINTER(ctypes.c_double)),
                               shape=(max(len(model.states), 1),))[:len(model.states)]
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names, xf))
    return (f"at t = {run.t_fail:.10g} ({at}) no mode of the circuit's ideal switches and "
            "diodes is consistent: no combination satisfies every element's law there (a "
            "diode would have to conduct into a capacitor it shorts, the state breaks a "
            "constraint of the mode it is in, such as an inductor current an open switch "
            "fixes at 0, or the mode it needs has no netlist: every diode of a bridge "
            "blocking leaves its load floating, whose potentials the ideal elements leave "
            "undetermined); check the initial state, or give the elements a finite Roff "
            "(or Ron > 0); the result holds the run up to there")


def _zeno_hint(run, surfaces, labels, kinds, n_events: int) -> str:
    """What to do about accumulating events, by what the last one was: a user event (a
    bounce written as an event with a reset), a contact's impacts, a relay's switchings
    or a non-smooth function's surface (a finite-time convergent switching law)."""
    ng = len(surfaces)
    last = run.ev_k[run.n_ev - 1] if run.n_ev else -1
    if ng <= last < ng + n_events:
        return ("a bouncing ball that comes to rest is a contact: ds.Stop(node, lower=..., "
                "restitution=e) ends its bounces in resting contact; otherwise make the "
                "event terminal, or stop the run before t")
    # a surface's own crossing, or the state starting or ending to slide on it
    j = last if 0 <= last < ng else (last - ng - n_events) % ng if ng and last >= 0 else -1
    kind = kinds[j] if 0 <= j < len(kinds) else None
    label = labels[j] if 0 <= j < len(labels) and labels[j] else None
    if kind in (_KIND.CONTACT, _KIND.GAP):
        return (f"the impacts on {label or 'a contact'} accumulate faster than they can be "
                "resolved; the result holds the motion up to there (a restitution closer "
                "to 0 brings the contact to rest sooner)")
    if kind == _KIND.HYST:
        return (f"the relay {label or ''} switches ever faster (chatter): widen its "
                "hysteresis band, or check the sign of its feedback").replace("  ", " ")
    if kind == _KIND.PLAIN and 0 <= j < ng:
        return (f"the switching surface {surfaces[j]} = 0 is crossed ever faster: a "
                "switching law that converges in finite time (x'' = -a sign(x) - b "
                "sign(x'), a twisting controller, settles at t after infinitely many "
                "switchings) or chatter; the run up to t is valid, and the state there is "
                "where the switchings converge. To go on past t, replace the sign by a "
                "smooth saturation (tanh(s/eps)) or start a new run there")
    return "the result holds the run up to there; stop the run before t"


def _failure_message(run, model, rate: float = float("nan"), span: float = 1.0,
                     mass_block: int = 0, surfaces=(), labels=(), kinds=(),
                     n_events: int = 0) -> str:
    """Why the run stopped, where, and what to do; one branch per failing Status. ``rate``
    is max |x'| at the failure point (a blow-up shows there before the state is large);
    ``kinds`` (of the surfaces) and ``n_events`` (the user's events) say what the events
    were."""
    xf = np.ctypeslib.as_array(ctypes.cast(run.x_fail, ctypes.POINTER(ctypes.c_double)),
                               shape=(max(len(model.states), 1),))[:len(model.states)]
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names, xf))
    t = run.t_fail
    status = Status(run.status)
    size = 1.0 + (float(np.max(np.abs(xf))) if xf.size else 0.0)
    if status is Status.NONFINITE and run.saw_nonfinite & 2 and not run.saw_nonfinite & 1:
        return (f"the Jacobian of the model is NaN or Inf at t = {t:.10g} ({at}), although the "
                "right-hand side is finite there (a cube or square root at zero?): Radau "
                "needs it; try method='RK45'")
    if status is Status.SMALL_STEP:
        hint = _small_step_hint(run, size, rate, span, mass_block)
        return f"the step size fell below the smallest resolvable at t = {t:.10g} ({at}): {hint}"
    if status is Status.ZENO:
        return (f"events accumulate at t = {t:.10g} at ever smaller intervals (Zeno behaviour "
                f"or chatter, {run.n_ev} events): stopped there ({at}); "
                + _zeno_hint(run, surfaces, labels, kinds, n_events))
    if status in (Status.SLIDING, Status.OUTSIDE, Status.RESTITUTION):
        return _surface_failure(status, run, t, at, surfaces, labels, kinds)
    return _plain_failure(status, run, t, at)


def _small_step_hint(run, size: float, rate: float, span: float, mass_block: int) -> str:
    """Why the step size fell below the resolvable: NaN or Inf on the way, a blow-up (the
    state or its rate without bound), or stiffness, a discontinuity or a singular mass
    matrix."""
    if run.saw_nonfinite & 1:
        return ("the right-hand side gave NaN or Inf on the way (a square root or "
                "logarithm of a negative number, a division by zero?)")
    if size > 1e10 or rate * min(span, 1.0) > 1e10 * size:
        return (f"the state or its rate grows without bound there (max |x'| = {rate:.3g}): "
                "a finite-time blow-up, " + ("a (nearly) singular mass matrix, "
                                             if mass_block else "")
                + "or parameters of wildly different scales?")
    return ("the model may be stiff (try method='Radau'), have a discontinuity that "
            "no event marks, or a singular mass matrix there")


def _surface_failure(status, run, t: float, at: str, surfaces, labels, kinds) -> str:
    """A stop at the last surface crossed: a sliding motion that cannot be decided, a
    state beyond a stop or an ideal diode's voltage, an impact's restitution outside
    [0, 1]."""
    last = run.ev_k[run.n_ev - 1] if run.n_ev else -1
    if status is Status.SLIDING:
        where = (f"the switching surface {surfaces[last]} = 0" if 0 <= last < len(surfaces)
                 else "a switching surface")
        if 0 <= last < len(labels) and labels[last]:  # a held integer, a play operator
            where = f"an edge of {labels[last]}"
        return (f"the motion on {where} at t = {t:.10g} ({at}) "
                "cannot be decided: the laws on its two sides push the state onto it, but no "
                "combination of them keeps it there (the surface's rate does not depend on "
                "the mode, or several surfaces meet and their sliding motions have no "
                "solution); the result holds the run up to there")
    if status is Status.OUTSIDE and 0 <= last < len(kinds) and kinds[last] == _KIND.DIODE:
        return (f"the state at t = {t:.10g} ({at}) has the ideal diode {labels[last]} "
                "blocking with its voltage above Vf: the capacitor it feeds would "
                "charge in no time, an impulse of current the ideal diode cannot carry; "
                "start (or reset) the capacitor at the source's voltage less Vf, or above it")
    if status is Status.OUTSIDE:
        part = labels[last] if 0 <= last < len(labels) and labels[last] else "a contact"
        gap = surfaces[last] if 0 <= last < len(surfaces) else "its gap"
        return (f"the state at t = {t:.10g} ({at}) is beyond the stop of {part}: its gap "
                f"{gap} is negative, or zero and closing; start with the gap open (> 0) or "
                "closed at rest (= 0), and keep resets outside the stops")
    part = labels[last] if 0 <= last < len(labels) and labels[last] else "a contact"
    return (f"an impact at t = {t:.10g} ({at}) on {part} has a restitution outside "
            "[0, 1] (check its parameter value: 0 is plastic, 1 elastic)")


def _plain_failure(status, run, t: float, at: str) -> str:
    """A stop that names only the time and the state: NaN or Inf, too many steps, a
    singular mass matrix, memory, Ctrl-C, or another status by its summary."""
    if status is Status.NONFINITE:
        return (f"the model returned NaN or Inf at t = {t:.10g} ({at}): check the initial "
                "state and parameters (a division by zero? a square root or fractional power "
                "of a negative number? z**(1/3) is the principal root, complex for z < 0: "
                "write sympy.real_root(z, 3) for the real one)")
    if status is Status.MAX_STEPS:
        return (f"more than max_steps = {run.max_steps} steps were needed by t = {t:.10g} "
                f"({at}): raise max_steps (or max_step, if it is small)")
    if status is Status.SINGULAR:
        return (f"the mass matrix became singular at t = {t:.10g} ({at}): a coordinate lost "
                "its inertia there (a singular configuration)")
    if status is Status.NOMEM:
        return (f"memory ran out at t = {t:.10g} ({at}) while recording the trajectory: "
                "stopped with what was recorded; pass t_eval to keep fewer points")
    if status is Status.INTERRUPTED:
        return f"interrupted (Ctrl-C) at t = {t:.10g} ({at}): the result holds the run so far"
    return f"the simulation failed at t = {t:.10g} ({at}): {status.summary}"


def _run_failure(prep, keep, cb, run, model, events, opts, x, p) -> str:
    """The message of a failed adaptive run (its status in ``run``): by its status, or that
    the model has no law there (a switched circuit with no consistent mode), with the
    constraint the state had left (a multiplier model)."""
    status = Status(run.status)
    rate = (_rate_at_failure(prep, keep, cb, run, len(model.states))
            if status is Status.SMALL_STEP else float("nan"))
    message = _failure_message(run, model, rate, opts.t1 - opts.t0, prep.mass_block,
                               _surface_names(prep, model), prep.code.labels,
                               prep.code.kinds, len(events))
    if _no_law_at_failure(prep, keep, cb, run, model):
        message = _no_mode_message(run, model)
    # a multiplier model: name the constraint the state had left
    return message + drift_note(model, prep.code.parameters,
                                keep["x_fail"][:len(x)], p, run.t_fail)


def _fixed_failure(run, keep, model, name: str) -> str:
    """The message of a failed fixed-step (symplectic) run: where, and, when the stage
    equations did not settle, to take a smaller step."""
    status = Status(run.status)
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names,
                                                      keep["x_fail"][:len(model.states)]))
    hint = (" (the stage equations' fixed-point iteration did not settle: take a "
            "smaller step)" if status is Status.NOT_CONVERGED else "")
    return (f"the {name} run failed at t = {run.t_fail:.10g} ({at}): "
            f"{status.summary}{hint}")

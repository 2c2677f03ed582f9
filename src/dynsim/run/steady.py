"""Periodic steady state of a model driven with period T, by shooting on the simulation.

A model x' = f(x, u(t), t) whose inputs (or explicit time dependence) repeat with period T
has a T-periodic solution through x* where the flow over one period returns to its start:
phi_T(x*) = x*. Shooting (Aprille and Trick, "Steady-state analysis of nonlinear circuits
with periodic inputs", Proc. IEEE 60, 1972) solves F(x) = phi_T(x) - x = 0 by Newton's
method; the monodromy matrix M = d phi_T / dx is taken by forward differences, its n + 1
runs done as one compiled batch. The eigenvalues of M at x* are the Floquet multipliers:
the periodic solution attracts nearby motions when all have modulus < 1. Switched models
(a converter's PWM, a rectifier's diode) are handled as the simulator handles them, by
their modes; M by differences includes the saltation at each switching instant as long as
the perturbations keep the sequence of modes, which their size (1e-6 of the state's scale)
does for transversal switchings. A probe that leaves the states a switched model allows
(the start on the edge of a diode's conduction, the probe just across it) is taken on the
other side instead (a backward difference).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..contract.model import contract_of
from ..core.errors import ModelError, ModelWarning
from ..core.signals import Signal, pulse, ramp, step, table
from ..core.symbols import t as time_symbol
from .simulate import (
    SimulationError,
    SimulationInterrupted,
    Trajectory,
    _signals,
    simulate,
    simulate_batch,
)

__all__ = ["PeriodicSteadyState", "periodic_steady_state"]


@dataclass(frozen=True)
class PeriodicSteadyState:
    """The periodic solution through ``state`` at ``t0`` (name -> value), its Floquet
    ``multipliers`` (eigenvalues of the monodromy matrix), ``stable`` (all |mu| < 1; None
    when the largest is within the shooting's resolution of 1), one period of the motion
    (``trajectory``), the Newton ``iterations`` and the final ``residual`` max |phi_T(x) - x|.
    """

    period: float
    t0: float
    state: dict
    multipliers: np.ndarray
    stable: bool | None
    trajectory: Trajectory
    iterations: int
    residual: float

    def __str__(self) -> str:
        body = ", ".join(f"{k} = {v:.10g}" for k, v in self.state.items())
        mu = ", ".join(f"{m:.6g}" for m in self.multipliers)
        verdict = {True: "stable", False: "unstable", None: "undecided (|mu| near 1)"}
        return (f"periodic steady state, period {self.period:g}, at t = {self.t0:g}: {body}\n"
                f"Floquet multipliers: {mu} ({verdict[self.stable]})")


def _batch(model, span, X, names, options):
    """One period from each row of X, as a batch whose failed members are reported in it
    (not raised)."""
    try:
        return simulate_batch(model, span, x0={nm: X[:, i] for i, nm in enumerate(names)},
                              t_eval=[span[1]], **options)
    except SimulationError as exc:
        if isinstance(exc, SimulationInterrupted) or not hasattr(exc.result, "failed"):
            raise
        return exc.result


def _probe(model, names, x, h, span, options) -> tuple[np.ndarray, np.ndarray]:
    """The states after one period from x (row 0) and from each probe x + h_j e_j (row
    j + 1), one batch, and the steps h used. A probe from which the run cannot start (a
    state no mode of a switched model allows: x on the edge of a diode's conduction, the
    probe just across it) is taken on the other side, x - h_j e_j, a backward difference;
    only x itself, or a state with neither side runnable, fails the shooting."""
    X = np.vstack([x, x + np.diag(h)])  # member 0: x; member j + 1: x + h_j e_j
    res = _batch(model, span, X, names, options)
    failed = list(res.failed)
    Y = res.states[:, -1, :].copy()
    if failed and 0 not in failed:
        h = h.copy()
        for b in failed:
            h[b - 1] = -h[b - 1]
        back = np.vstack([x + h[b - 1] * np.eye(len(x))[b - 1] for b in failed])
        again = _batch(model, span, back, names, options)
        for k, b in enumerate(failed):
            if k in again.failed:
                raise ModelError(f"the shooting runs from {dict(zip(names, X[b]))} and "
                                 f"{dict(zip(names, back[k]))} failed: {res.messages[b]}")
            Y[b] = again.states[k, -1, :]
        return Y, h
    if failed:
        b = failed[0]
        raise ModelError(f"the shooting run from {dict(zip(names, X[b]))} failed: "
                         f"{res.messages[b]}")
    return Y, h


def periodic_steady_state(model, period: float, guess: Mapping | None = None,
                          inputs: Mapping | None = None, params: Mapping | None = None,
                          t0: float = 0.0, tol: float | None = None, max_iter: int = 30,
                          rtol: float = 1e-10, atol: float = 1e-12, method: str = "auto",
                          t_eval=None) -> PeriodicSteadyState:
    """The T-periodic solution of ``model`` driven by T-periodic ``inputs`` (see the
    module): x* with phi_T(x*) = x* from ``guess`` (a dict of state values, missing ones
    0), to ``tol`` (default 100 (atol + rtol max|x|)), with its Floquet multipliers.

    The inputs and the model's explicit time dependence must repeat with period T: T
    must be a multiple of every periodic input's period (a pulse's period, a sine's
    1/frequency; constants, and steps whose edge is at or before t0, repeat with any T).
    Otherwise the fixed point of the T-map exists all the same and is no periodic solution,
    so a T that is not such a multiple is refused, naming the input (see
    :func:`check_period`). A Python function of t, or a time dependence whose period
    SymPy cannot find, is checked at sample points: refused where u(t + T) != u(t), else
    accepted with a ModelWarning (samples are no proof). Raises ModelError when Newton's
    method does not converge (the last residual is in the message) or the monodromy has a
    multiplier 1 (a drifting state: no isolated periodic solution).
    """
    contract = contract_of(model)
    names = list(contract.state_names)
    n = len(names)
    try:
        T = float(period)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"period must be a positive number, not {period!r}") from exc
    if not (np.isfinite(T) and T > 0):
        raise ModelError(f"period must be a positive, finite number, not {period!r}")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ModelError(f"max_iter must be a positive whole number, not {max_iter!r}")
    check_period(contract, T, float(t0), inputs, params)
    x = np.zeros(n)
    for key, value in (guess or {}).items():
        x[contract.state_index(key, "guess")] = float(value)
    span = (float(t0), float(t0) + T)
    options = dict(inputs=inputs, params=params, rtol=rtol, atol=atol, method=method)
    M = np.eye(n)
    residual = np.inf
    iterations = 0
    for iterations in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        h = 1e-6 * np.maximum(1.0, np.abs(x))
        Y, h = _probe(model, names, x, h, span, options)
        F = Y[0] - x
        M = ((Y[1:] - Y[0]) / h[:, None]).T  # M[i, j] = d phi_i / d x_j
        scale = 100 * (atol + rtol * max(1.0, float(np.max(np.abs(Y[0])))))
        limit = scale if tol is None else float(tol)
        residual = float(np.max(np.abs(F))) if n else 0.0
        if residual <= limit:
            x = Y[0]  # the state after one period: the fixed point to the tolerance
            break
        J = M - np.eye(n)
        # a multiplier within the differences' resolution (1e-6) of 1: J is singular. The
        # multipliers, not J's singular values: those change with the states' units (a
        # boost at L = 1 H, C = 1 uF has M[v, i] ~ T/C = 20 V/A and M[i, v] ~ T/L, and
        # J's smallest singular value 1e-5 against its multipliers' 1e-2 from 1)
        if not np.all(np.isfinite(J)) or (n and np.min(np.abs(np.linalg.eigvals(M) - 1.0))
                                          <= 1e-6):
            raise ModelError(
                "no isolated periodic steady state: the monodromy matrix has a Floquet "
                "multiplier at 1 (a state that drifts or is neutral over a period, e.g. a "
                "free integrator); fix that state (a load, a reference) or shoot on a model "
                "without it")
        x = x - np.linalg.solve(J, F)
    else:
        raise ModelError(
            f"the shooting for a periodic steady state did not converge in {max_iter} "
            f"Newton iterations (last max |phi_T(x) - x| = {residual:.3g}); give a better "
            "guess= (e.g. the state after simulating a few periods) or raise max_iter")
    mu = np.linalg.eigvals(M) if n else np.zeros(0)
    order = np.argsort(-np.abs(mu))
    mu = mu[order]
    if np.all(np.abs(mu.imag) <= 1e-12 * np.maximum(1.0, np.abs(mu.real))):
        mu = mu.real
    largest = float(np.max(np.abs(mu))) if n else 0.0
    stable = None if abs(largest - 1.0) <= 1e-6 else bool(largest < 1.0)
    try:
        traj = simulate(model, span, x0=dict(zip(names, x)), t_eval=t_eval, **options)
    except SimulationError as exc:  # pragma: no cover - the batch just ran this span
        raise ModelError(f"the periodic solution could not be simulated again: {exc}") from exc
    return PeriodicSteadyState(T, float(t0), dict(zip(names, map(float, x))), mu, stable,
                               traj, iterations, residual)


# ----------------------------------------------------------------- the period's check --
#: T / P within this relative distance of a whole number counts as a multiple: a period
#: typed as 1/f (0.02 for 50 Hz) is a multiple to the rounding of the division
_MULTIPLE = 1e-9
_SAMPLES = 256


def _multiple(T: float, P: float) -> bool:
    k = T / P
    return round(k) >= 1 and abs(k - round(k)) <= _MULTIPLE * max(1.0, k)


def _repeats(f, T: float, t0: float) -> bool:
    """f(t + T) = f(t) at sample instants of [t0, t0 + 3 T] (to 1e-9 of f's size)."""
    ts = t0 + 3 * T * np.random.default_rng(20240).random(_SAMPLES)
    a, b = np.asarray(f(ts), dtype=float), np.asarray(f(ts + T), dtype=float)
    size = 1.0 + float(np.max(np.abs(a), initial=0.0))
    return bool(np.all(np.abs(a - b) <= 1e-9 * size))


def _no_repeat(leaf: Signal, t0: float) -> str:
    """Why an elementary signal does not repeat after t0, and what to do."""
    if isinstance(leaf, step):
        return (f"switches at t = {leaf.at:g}, after t0 = {t0:g}, and never again: start "
                f"the shooting after its edge (t0={leaf.at:g})")
    if isinstance(leaf, ramp):
        return "grows without bound and never repeats"
    if isinstance(leaf, pulse):
        return (f"is 0 until it starts at t = {leaf.at:g}, after t0 = {t0:g}: start the "
                f"shooting there (t0={leaf.at:g}) or give the pulse at <= t0")
    if isinstance(leaf, table):
        return (f"varies until t = {leaf.times[-1]:g} and then stays: a measured table does "
                "not repeat")
    return "does not repeat"  # pragma: no cover - every aperiodic signal is named above


def check_period(model, period: float, t0: float, inputs: Mapping | None,
                 params: Mapping | None) -> None:
    """Refuse a period T that the inputs or the model's explicit time dependence do not
    repeat with (see :func:`periodic_steady_state`); warn where that can only be sampled."""
    contract = contract_of(model)
    T = float(period)
    sampled = []
    for j, sig in _signals(contract, inputs).items():
        name = contract.inputs[j].name
        leaves = sig.leaves()
        shown = repr(sig) if len(leaves) == 1 else f"a combination holding {leaves[0]!r}"
        bad = None
        for leaf in leaves:
            P = leaf.period_after(t0)
            if P is None:
                bad = bad or "unknown"
            elif P == math.inf:
                bad = f"input {name} = {leaf!r} {_no_repeat(leaf, t0)}"
                break
            elif P > 0 and not _multiple(T, P):
                bad = (f"input {name} = {leaf!r} has period {P:g}; T = {T:g} is not a "
                       f"multiple of it (T / {P:g} = {T / P:.6g}): pass period={P:g} or a "
                       "multiple")
        if bad is None:
            continue
        if len(leaves) > 1 or bad == "unknown":
            # the parts' periods are sufficient, not necessary (sin^2 repeats with half
            # the sine's period), and a Python function says nothing: sample
            if not _repeats(sig, T, t0):
                what = bad if bad != "unknown" else f"input {name} ({shown})"
                raise ModelError(
                    f"periodic_steady_state: {what}; u(t + T) differs from u(t), so the "
                    f"fixed point of the T-map is no periodic solution (T = {T:g})")
            if bad == "unknown":
                sampled.append(f"input {name}")
            continue
        raise ModelError(f"periodic_steady_state: {bad}; the fixed point of the T-map "
                         "would be no periodic solution")
    sampled += _check_explicit_time(contract, T, t0, params)
    if sampled:
        warnings.warn(
            f"periodic_steady_state: dynsim cannot tell the period of {', '.join(sampled)} "
            f"(a Python function of t, or a time dependence SymPy finds no period of); "
            f"it repeated with T = {T:g} at {_SAMPLES} sample instants, which is no proof: "
            "the result is a periodic steady state only if it truly repeats with T",
            ModelWarning, stacklevel=3)


def _check_explicit_time(contract, T: float, t0: float, params) -> list[str]:
    """The rates and E entries that hold t explicitly. Each passes when the periods of its
    parts that depend on t alone (SymPy's periodicity) all divide T; otherwise it is
    sampled at a random state: refused where it does not repeat with T, named for the
    warning where it does but a part's period is unknown."""
    if not contract.depends_on_time:
        return []
    tt = contract.time
    values = contract.resolve_params(params)
    entries = [(f"the rate of {contract.state_names[k]}", e) for k, e in enumerate(contract.phi)]
    entries += [(f"E[{i}, {j}]", e) for i, j, e in contract.E.entries()]
    sampled = []
    for what, e in entries:
        if not e.has(tt):
            continue
        user = shown = sp.sympify(contract.table.to_sympy(e.subs(values) if values else e))
        # the states are functions of t (coordinates): held as plain symbols here
        user = user.xreplace({d: sp.Dummy(f"{d.expr.func.__name__}_dot")
                              for d in user.atoms(sp.Derivative)})
        user = user.xreplace({f: sp.Dummy(f.func.__name__) for f in user.atoms(AppliedUndef)})
        # the parts that depend on t alone (sin(2 pi t) inside a diode's Piecewise): the
        # entry repeats with every common multiple of their periods
        periods = [_period(part) for part in _time_parts(user)]
        wrong = next((P for P in periods if P is not None and not _multiple(T, P)), None)
        if all(P is not None for P in periods) and wrong is None:
            continue
        others = sorted(user.free_symbols - {time_symbol}, key=str)
        f = sp.lambdify([time_symbol, *others], user, "numpy")
        point = np.random.default_rng(7).uniform(-1.0, 1.0, len(others))
        if not _repeats(lambda ts, f=f, point=point: f(ts, *point) + 0 * ts, T, t0):
            why = (f"with period {wrong:g}; T = {T:g} is not a multiple of it: pass "
                   f"period={wrong:g} or a multiple" if wrong is not None else
                   f"and does not repeat with T = {T:g} (its value at t + T differs from "
                   "that at t)")
            raise ModelError(f"periodic_steady_state: {what}, {shown}, depends on t {why}")
        if any(P is None for P in periods):
            sampled.append(what)
    return sampled


def _time_parts(e) -> list:
    """The largest subexpressions of ``e`` that depend on t and nothing else."""
    if not e.has(time_symbol):
        return []
    if e.free_symbols == {time_symbol}:
        return [e]
    return [part for a in e.args for part in _time_parts(a)]


def _period(e) -> float | None:
    """SymPy's period of a function of t alone, None where it finds none."""
    try:
        P = sp.periodicity(e, time_symbol)
    except Exception:  # noqa: BLE001 - SymPy's solvers raise several kinds here
        return None
    return float(P) if P is not None and P.is_number and P.is_positive else None

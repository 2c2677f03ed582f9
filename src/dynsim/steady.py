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

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import ModelError
from .model import contract_of
from .simulate import SimulationError, SimulationInterrupted, Trajectory, simulate, simulate_batch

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

    The inputs must repeat with period T (a pulse of that period, a sine of frequency
    1/T); dynsim cannot check that for functions of t, so say so in your own terms by the
    period you pass. Raises ModelError when Newton's method does not converge (the last
    residual is in the message) or the monodromy has a multiplier 1 (a drifting state: no
    isolated periodic solution).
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
        # a multiplier within the differences' resolution (1e-6) of 1: J is singular
        if not np.all(np.isfinite(J)) or np.linalg.svd(J, compute_uv=False).min() \
                <= 1e-6 * max(1.0, float(np.linalg.norm(M, 2))):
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

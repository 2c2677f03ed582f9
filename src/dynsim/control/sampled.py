"""Sampled (digital) control: a controller executed at the instants t_k = k T with its
output held in between (zero-order hold), run exactly at those instants by the compiled
simulator (see next_sample in csrc/solvers.c: each instant is k times T, never a running
sum, so there is no drift over 10^6 samples).

A linear controller x' = A x + B e, u = C x + D e is discretized (Franklin, Powell and
Workman, Digital Control of Dynamic Systems, ch. 6; scipy.signal.cont2discrete):

    "zoh":    Ad = exp(A T), Bd = integral_0^T exp(A s) ds B, Cd = C, Dd = D (exact for an
              input held over the period);
    "tustin": s = (2/T) (z - 1)/(z + 1), the bilinear map.

At t_k the held states update from the values just before: u_k = Cd z_k + Dd e(t_k)
(quantized to ``quantization`` q as q floor(e/q + 1/2), an ADC) and z_{k+1} = Ad z_k + Bd e;
u_k is held until t_{k+1}. With ``delay`` (one sample of computation time) the output
applied over [t_k, t_{k+1}) is the one computed at t_{k-1}.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp

from ..contract.model import system_name
from ..core.errors import ModelError
from ..core.symbols import Input
from ..form.statespace import StateSpace
from ..numeric import lti
from .interconnect import Static

__all__ = ["Discrete", "discrete_update"]


def discrete_update(updates: Mapping, outputs: Mapping, states: Sequence, inputs: Sequence,
                    sample_time: float, initial=None, name: str = "ctrl") -> StateSpace:
    """A controller given by its update x[k+1] = f(x[k], y[k]) (``updates``: state ->
    expression in the states, the inputs and t) and its held outputs (``outputs``: name ->
    expression in the states). Every state is held between samples."""
    states = list(states)
    for nm, e in outputs.items():
        if any(isinstance(s, Input) for s in sp.sympify(e).free_symbols):
            raise ModelError(f"{name}: output {nm} holds an input; a sampled controller's "
                             "output is held, a function of its states only (hold the "
                             "computed value in a state of its own)")
    n = len(states)
    E = [[1 if i == j else 0 for j in range(n)] for i in range(n)]
    return StateSpace.from_implicit(E, [0] * n, states, inputs=list(inputs),
                                    outputs=dict(outputs), name=name, updates=updates,
                                    sample_time=sample_time)


def Discrete(controller, dt: float, method: str = "zoh", delay: bool = False,
             quantization: float | None = None, limits: tuple | None = None,
             params: Mapping | None = None, name: str | None = None) -> StateSpace:
    """The linear ``controller`` (a model or Static block: ds.PID without limits,
    ds.TransferFunction, ds.LinearSystem) run every ``dt`` seconds with its outputs held
    (see the module docstring); ``limits=(lo, hi)`` saturates the held output, ``params``
    gives values to the controller's symbolic gains. The result keeps the controller's
    signal names ("pid.e", "pid.u")."""
    if method not in ("zoh", "tustin"):
        raise ModelError(f"Discrete: method is 'zoh' or 'tustin', not {method!r}")
    try:
        T = float(dt)
    except (TypeError, ValueError):
        T = float("nan")
    if not (np.isfinite(T) and T > 0):
        raise ModelError(f"Discrete: dt must be a positive number of seconds, not {dt!r}")
    base = controller.name or "ctrl"
    name = system_name(name) or base
    A, B, C, D, in_syms, out_names = _linear(controller, params, base)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n:
        # scipy.signal on first use: it imports scipy.optimize (0.4 s), which most users
        # of dynsim never need at start-up
        from scipy.signal import cont2discrete  # noqa: PLC0415 - start-up time

        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), T,
                                          method="zoh" if method == "zoh" else "bilinear")
    else:
        Ad, Bd, Cd, Dd = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D
    e = sp.Matrix(len(in_syms), 1, list(in_syms))
    if quantization is not None:
        q = float(quantization)
        if not (np.isfinite(q) and q > 0):
            raise ModelError(f"Discrete: quantization must be a positive step, not "
                             f"{quantization!r}")
        e = e.applyfunc(lambda v: q * sp.floor(v / q + sp.S.Half))
    z = sp.Matrix(n, 1, [sp.Symbol(f"{name}.z{k}", real=True) for k in range(n)])
    held = sp.Matrix([sp.Symbol(f"{name}.{o}_held", real=True) for o in out_names])
    law = _matrix(Cd) * z + _matrix(Dd) * e
    if limits is not None:
        lo, hi = limits
        law = law.applyfunc(lambda v: sp.Min(sp.Max(v, lo), hi))
    updates = {z[k]: (_matrix(Ad) * z + _matrix(Bd) * e)[k] for k in range(n)}
    states = [*z, *held]
    if delay:
        computed = sp.Matrix([sp.Symbol(f"{name}.{o}_next", real=True) for o in out_names])
        updates.update({held[k]: computed[k] for k in range(p)})
        updates.update({computed[k]: law[k] for k in range(p)})
        states += list(computed)
    else:
        updates.update({held[k]: law[k] for k in range(p)})
    return discrete_update(updates, {o: held[k] for k, o in enumerate(out_names)}, states,
                           in_syms, T, name=name)


def _matrix(a) -> sp.Matrix:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return sp.Matrix(a.shape[0], a.shape[1], [sp.Float(float(v)) for v in a.ravel()])


def _linear(controller, params, base):
    """(A, B, C, D) in numbers, the input symbols and the output names of a linear
    controller."""
    if isinstance(controller, Static):
        outs = list(controller.outputs)
        us = list(controller.inputs)
        D = sp.Matrix([[sp.diff(controller.outputs[o], u) for u in us] for o in outs])
        rest = [sp.simplify(controller.outputs[o] - sum(D[i, j] * us[j]
                                                        for j in range(len(us))))
                for i, o in enumerate(outs)]
        if any(r.free_symbols & set(us) or r != 0 for r in rest) or any(
                d.free_symbols & set(us) for d in D):
            raise ModelError(f"Discrete: the block {base} is not a linear map of its inputs")
        D = D.subs(dict(params or {}))
        return (np.zeros((0, 0)), np.zeros((0, len(us))), np.zeros((len(outs), 0)),
                _numbers(D, base), us, outs)
    if not isinstance(controller, StateSpace):
        raise ModelError(f"Discrete: {controller!r} is not a controller model")
    model = controller.contract
    if model.samples:
        raise ModelError(f"Discrete: the controller {base} is sampled already")
    try:
        lti.structure(model)
    except lti.NotLinear as exc:
        raise ModelError(f"Discrete: the controller {base} must be linear time-invariant (a "
                         f"PID without limits, a transfer function, a linear system), and "
                         f"{exc}") from None
    form = lti.form(model, model.resolve_params(params, required=True))
    if np.any(form.f) or np.any(form.h):
        raise ModelError(f"Discrete: the controller {base} has constant terms (an offset "
                         "at zero input): write it in deviations")
    A, Bm, c = form.explicit()
    A = A.toarray() if hasattr(A, "toarray") else np.asarray(A)
    Bm = Bm.toarray() if hasattr(Bm, "toarray") else np.asarray(Bm)
    return (A, Bm, form.C.toarray(), form.D.toarray(), list(controller.inputs),
            list(controller.output_names))


def _numbers(M: sp.Matrix, base: str) -> np.ndarray:
    try:
        return np.array(M.evalf(), dtype=float).reshape(M.shape)
    except (TypeError, ValueError):
        raise ModelError(f"Discrete: the gains of {base} are symbolic: give params=") \
            from None

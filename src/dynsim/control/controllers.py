"""Controllers as models: PID, transfer functions, linear systems, state feedback, observers.

Each is a named :class:`~dynsim.form.statespace.StateSpace` (or, without states, a
:class:`~dynsim.control.interconnect.Static` map) whose signals connect by name
(:func:`dynsim.control.interconnect.interconnect`). Gains are numbers or parameters (symbols).

PID (Astrom and Hagglund, Advanced PID Control, ISA 2006, ch. 3), with setpoint weights
b and c, derivative filter Tf and actuator limits:

    v = kp (b r - y) + I + D,   I' = ki (r - y) [+ anti-windup],
    D = kd s / (1 + s Tf) (c r - y):  xf' = (c r - y - xf) / Tf,  D = kd (c r - y - xf) / Tf,
    u = sat(v, lo, hi).

With one input (``PID(...)`` without b, c) the input is the error e = r - y and
v = kp e + I + D. Anti-windup: "clamping" stops the integrator while the output is
saturated and the error drives it further (conditional integration); "back-calculation"
feeds I' += (u - v) / Tt back (Tt defaults to sqrt(Ti Td), or Ti without a derivative).

A transfer function num(s)/den(s) (coefficients highest power first, python-control's
convention) is realized in controllable canonical form (Ogata, Modern Control Engineering,
9-4); it must be proper.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..contract.model import system_name
from ..core.errors import ModelError
from ..core.symbols import Input
from ..core.symbols import s as laplace_s
from ..describe.blocks import saturation
from ..form.statespace import StateSpace
from .interconnect import Static

__all__ = ["PID", "TransferFunction", "LinearSystem", "StateFeedback", "observer"]


def _gain(value, what: str, owner: str) -> sp.Expr:
    try:
        g = sp.sympify(value)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{owner}: {what} = {value!r} is not a number or a symbol") from exc
    if not isinstance(g, sp.Expr) or g.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ModelError(f"{owner}: {what} = {value!r} is not a finite number or a symbol")
    if g.is_number and not g.is_real:
        raise ModelError(f"{owner}: {what} = {value!r} is not real")
    return g


def PID(kp=0, ki=0, kd=0, Tf=None, limits: tuple | None = None,
        anti_windup: str | None = None, b=None, c=None, Tt=None,
        name: str = "pid") -> StateSpace:
    """A PID controller (see the module docstring): inputs ``e`` (the error) or, with a
    setpoint weight b or c, ``r`` and ``y``; output ``u``; states ``<name>.I`` (with ki)
    and ``<name>.xf`` (with kd). ``limits=(lo, hi)`` saturates u; ``anti_windup`` is None,
    "clamping" or "back-calculation" (which needs limits)."""
    owner = f"PID {name}"
    kp, ki, kd = (_gain(v, k, owner) for v, k in ((kp, "kp"), (ki, "ki"), (kd, "kd")))
    if kd != 0 and Tf is None:
        raise ModelError(f"{owner}: a derivative gain needs a filter time constant Tf (an "
                         "ideal derivative kd s is improper): PID(..., kd=..., Tf=...)")
    if Tf is not None:
        Tf = _gain(Tf, "Tf", owner)
        if Tf.is_number and not Tf.is_positive:
            raise ModelError(f"{owner}: Tf = {Tf} must be positive")
    if anti_windup not in (None, "clamping", "back-calculation"):
        raise ModelError(f"{owner}: anti_windup is None, 'clamping' or 'back-calculation', "
                         f"not {anti_windup!r}")
    if anti_windup and limits is None:
        raise ModelError(f"{owner}: anti_windup={anti_windup!r} acts at the output limits: "
                         "give limits=(lo, hi)")
    if anti_windup and ki == 0:
        raise ModelError(f"{owner}: anti_windup needs an integral action (ki != 0)")
    weighted = b is not None or c is not None
    if weighted:
        r, y = _own_input(name, "r"), _own_input(name, "y")
        b = _gain(1 if b is None else b, "b", owner)
        c = _gain(1 if c is None else c, "c", owner)
        e, ep, ed, inputs = r - y, b * r - y, c * r - y, [r, y]
    else:
        e = _own_input(name, "e")
        ep = ed = e
        inputs = [e]
    states, rates = [], []
    v = kp * ep
    if ki != 0:
        integral = sp.Symbol(f"{name}.I", real=True)
        states.append(integral)
        v += integral
    if kd != 0:
        xf = sp.Symbol(f"{name}.xf", real=True)
        states.append(xf)
        v += kd * (ed - xf) / Tf
    if limits is not None:
        if len(limits) != 2:
            raise ModelError(f"{owner}: limits is (lo, hi), not {limits!r}")
        lo, hi = (_gain(x, w, owner) for x, w in zip(limits, ("lo", "hi"), strict=True))
        u = saturation(v, lo, hi)
    else:
        u = v
    if ki != 0:
        rate = ki * e
        if anti_windup == "clamping":
            rate = sp.Piecewise((0, (v > hi) & (ki * e > 0)), (0, (v < lo) & (ki * e < 0)),
                                (rate, True))
        elif anti_windup == "back-calculation":
            if Tt is None:
                if kp == 0:
                    raise ModelError(f"{owner}: back-calculation needs its time constant Tt "
                                     "(no kp to derive Ti = kp/ki from): give Tt=")
                Ti = kp / ki
                Tt = sp.sqrt(Ti * kd / kp) if kd != 0 else Ti
            Tt = _gain(Tt, "Tt", owner)
            rate = rate + (u - v) / Tt
        rates.append(rate)
    if kd != 0:
        rates.append((ed - states[-1]) / Tf)
    if not states:
        return Static({"u": u}, inputs, name=name)
    return StateSpace(rates, states, inputs=inputs, outputs={"u": u}, name=name)


def _own_input(block: str, signal: str) -> Input:
    """The input ``signal`` of the block ``block``: the symbol named "block.signal", unique
    to the block (an interconnection refers to it as that name)."""
    system_name(block)
    return Input(f"{block}.{signal}")


def _signal_names(names: Sequence[str], kind: str, owner: str) -> list[str]:
    """A block's signal names, checked: identifiers (an interconnection refers to them as
    "block.name"), each once (a dict of outputs keyed by name would keep only the last of
    two, silently dropping a row of C)."""
    if isinstance(names, str):
        raise ModelError(f"{owner}: {kind}s must be a list of names such as ['y0', 'y1'], "
                         f"not the string {names!r}")
    names = list(names)
    for nm in names:
        if not (isinstance(nm, str) and nm.isidentifier()):
            raise ModelError(f"{owner}: the {kind} name {nm!r} is not an identifier (such "
                             "as 'u' or 'y1'): an interconnection refers to it as "
                             f"'<system>.<{kind}>'")
    twice = sorted({nm for nm in names if names.count(nm) > 1})
    if twice:
        raise ModelError(f"{owner}: {kind} {twice[0]} is named twice; give each {kind} "
                         "its own name")
    return names


def _coefficients(poly, what: str, owner: str) -> list[sp.Expr]:
    if isinstance(poly, sp.Expr):
        return sp.Poly(poly, laplace_s).all_coeffs()
    if isinstance(poly, Sequence) and not isinstance(poly, str) and len(poly):
        return [_gain(c, what, owner) for c in poly]
    return [_gain(poly, what, owner)]


def TransferFunction(num, den=None, name: str = "tf") -> StateSpace | Static:
    """num(s)/den(s) as a model with input ``u`` and output ``y``: coefficient lists
    (highest power first) or SymPy expressions in ``ds.s``; ``den`` None takes ``num`` as
    the whole rational expression. Controllable canonical form; a static gain has no
    states."""
    owner = f"TransferFunction {name}"
    if den is None:
        expr = sp.sympify(num)
        num_e, den_e = sp.fraction(sp.together(expr))
        num, den = num_e, den_e
    n_c = _coefficients(num, "num", owner)
    d_c = _coefficients(den, "den", owner)
    while len(d_c) > 1 and d_c[0] == 0:
        d_c = d_c[1:]
    while len(n_c) > 1 and n_c[0] == 0:
        n_c = n_c[1:]
    if d_c[0] == 0:
        raise ModelError(f"{owner}: the denominator is zero")
    if len(n_c) > len(d_c):
        raise ModelError(f"{owner}: num has degree {len(n_c) - 1} above den's "
                         f"{len(d_c) - 1}: the transfer function is improper (not causal)")
    a0 = d_c[0]
    d_c = [sp.simplify(c / a0) for c in d_c]
    n_c = [sp.simplify(c / a0) for c in n_c]
    order = len(d_c) - 1
    n_c = [sp.S.Zero] * (order + 1 - len(n_c)) + n_c
    u = _own_input(name, "u")
    Dff = n_c[0]
    if order == 0:
        return Static({"y": Dff * u}, [u], name=name)
    xs = [sp.Symbol(f"{name}.x{k + 1}", real=True) for k in range(order)]
    # x1' = x2, ..., x_n' = -a_n x1 - ... - a_1 x_n + u;  y = sum (b_k - a_k b_0) x + b_0 u
    a = d_c[1:]           # a_1 .. a_n (s^{n-1} .. s^0)
    bcoef = n_c[1:]
    rates = [xs[k + 1] for k in range(order - 1)]
    rates.append(-sum(a[order - 1 - k] * xs[k] for k in range(order)) + u)
    y = sum((bcoef[order - 1 - k] - a[order - 1 - k] * Dff) * xs[k] for k in range(order))
    return StateSpace(rates, xs, inputs=[u], outputs={"y": y + Dff * u}, name=name)


def LinearSystem(A, B, C, D=None, name: str = "sys", inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None) -> StateSpace | Static:
    """x' = A x + B u, y = C x + D u (numbers or symbols); inputs ``u0, u1, ...`` and
    outputs ``y0, y1, ...`` unless named; states ``<name>.x0, ...``."""
    owner = f"LinearSystem {name}"
    A, B, C = sp.Matrix(A), sp.Matrix(B), sp.Matrix(C)
    n = A.rows
    if A.cols != n or B.rows != n or C.cols != n:
        raise ModelError(f"{owner}: A is {A.rows} x {A.cols}, B {B.rows} x {B.cols}, C "
                         f"{C.rows} x {C.cols}: A must be square and B, C match its size")
    m, p = B.cols, C.rows
    D = sp.zeros(p, m) if D is None else sp.Matrix(D)
    if D.shape != (p, m):
        raise ModelError(f"{owner}: D is {D.rows} x {D.cols}, not {p} x {m}")
    in_names = _signal_names(inputs, "input", owner) if inputs is not None \
        else [f"u{k}" for k in range(m)]
    out_names = _signal_names(outputs, "output", owner) if outputs is not None \
        else [f"y{k}" for k in range(p)]
    if len(in_names) != m or len(out_names) != p:
        raise ModelError(f"{owner}: {m} inputs and {p} outputs need as many names")
    us = [_own_input(name, nm) for nm in in_names]
    uvec = sp.Matrix(us)
    if n == 0:
        return Static({nm: (D * uvec)[k] for k, nm in enumerate(out_names)}, us, name=name)
    xs = sp.Matrix([sp.Symbol(f"{name}.x{k}", real=True) for k in range(n)])
    f = A * xs + B * uvec
    y = C * xs + D * uvec
    return StateSpace(list(f), list(xs), inputs=us,
                      outputs={nm: y[k] for k, nm in enumerate(out_names)}, name=name)


def StateFeedback(K, states: Sequence[str], inputs: Sequence[str], x0=None, u0=None,
                  name: str = "K") -> Static:
    """u = u0 - K (x - x0): a static map with one input per plant state (named as the
    states, ``states``) and one output per plant input (``inputs``); connect it with
    :func:`dynsim.control.interconnect.state_feedback`. x0 and u0 (dicts by name, or sequences)
    are the operating point the gain was designed about (default 0)."""
    K = sp.Matrix(K)
    owner = f"StateFeedback {name}"
    states = _signal_names(states, "state", owner)
    inputs = _signal_names(inputs, "input", owner)
    if K.shape != (len(inputs), len(states)):
        raise ModelError(f"{owner}: K is {K.rows} x {K.cols}, not {len(inputs)} x "
                         f"{len(states)} (one row per input, one column per state)")

    def point(values, names):
        if values is None:
            return [sp.S.Zero] * len(names)
        if isinstance(values, dict):
            return [sp.sympify(values.get(nm, 0)) for nm in names]
        return [sp.sympify(v) for v in values]

    xs0, us0 = point(x0, states), point(u0, inputs)
    xin = [_own_input(name, nm) for nm in states]
    out = {}
    for i, nm in enumerate(inputs):
        out[nm] = us0[i] - sum(K[i, j] * (xin[j] - xs0[j]) for j in range(len(states)))
    return Static(out, xin, name=name)


def observer(lin, L, name: str = "obs") -> StateSpace:
    """The Luenberger observer of a linear model (about its operating point):
    xh' = A xh + B du + L (dy - C xh - D du), with inputs the plant's inputs and outputs
    (their names), outputs the estimated states (the plant's state names; the observer's
    states are "<name>.<state>_hat"), the deviations from x0, u0, y0 added back. ``L`` is
    n x p (see :func:`dynsim.control.design.observer_gain`)."""
    A, B, C, D = (sp.Matrix(M) for M in (lin.A, lin.B, lin.C, lin.D))
    L = sp.Matrix(L)
    n, p = A.rows, C.rows
    if L.shape != (n, p):
        raise ModelError(f"observer {name}: L is {L.rows} x {L.cols}, not {n} x {p}")
    us = [_own_input(name, nm) for nm in lin.input_names]
    ys = [_own_input(name, nm) for nm in lin.output_names]
    du = sp.Matrix([u - sp.sympify(lin.u0.get(nm, 0)) for u, nm in
                    zip(us, lin.input_names, strict=True)])
    dy = sp.Matrix([y - sp.sympify(lin.y0.get(nm, 0)) for y, nm in
                    zip(ys, lin.output_names, strict=True)])
    xh = sp.Matrix([sp.Symbol(f"{name}.{nm}_hat", real=True) for nm in lin.state_names])
    f = A * xh + B * du + L * (dy - C * xh - D * du)
    outs = {nm: xh[k] + sp.sympify(lin.x0.get(nm, 0)) for k, nm in enumerate(lin.state_names)}
    return StateSpace(list(f), list(xh), inputs=[*us, *ys], outputs=outs, name=name)

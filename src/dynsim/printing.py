"""Readable text and LaTeX for every result: equations, derivations, matrices.

Derivatives of coordinates print in dot notation (x' as x_dot in text, \\dot{x} in LaTeX), the
way they are written on paper.
"""

from __future__ import annotations

import sympy as sp
from sympy.core.function import AppliedUndef

from .symbols import t


class Printable:
    """Mixin: ``str`` is the readable form; notebooks get ``_repr_latex_``."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__}>\n{self}"

    def _repr_latex_(self) -> str:  # pragma: no cover - overridden
        return "$" + sp.latex(sp.Symbol(str(self))) + "$"


def _dot_symbols(expr, latex: bool):
    """Replace q(t), q', q'' by plain symbols named as on paper."""
    expr = sp.sympify(expr)
    repl = {}
    for d in expr.atoms(sp.Derivative):
        if isinstance(d.expr, AppliedUndef) and d.variables and set(d.variables) == {t}:
            order = len(d.variables)
            name = d.expr.func.__name__
            if latex:
                label = {1: r"\dot{%s}", 2: r"\ddot{%s}"}.get(order, "%s^{(" + str(order) + ")}")
                repl[d] = sp.Symbol(label % sp.latex(sp.Symbol(name)))
            else:
                repl[d] = sp.Symbol(name + {1: "'", 2: "''"}.get(order, f"^({order})"))
    for f in expr.atoms(AppliedUndef):
        if f.args == (t,):
            repl[f] = sp.Symbol(f.func.__name__)
    return expr.xreplace(repl) if repl else expr


def text(expr) -> str:
    """Compact one-line text of an expression, matrix or equation in dot notation."""
    if isinstance(expr, sp.MatrixBase):
        return sp.pretty(expr.applyfunc(lambda e: _dot_symbols(e, False)), use_unicode=True)
    return sp.sstr(_dot_symbols(expr, False))


def latex(expr) -> str:
    if isinstance(expr, sp.MatrixBase):
        return sp.latex(expr.applyfunc(lambda e: _dot_symbols(e, True)))
    return sp.latex(_dot_symbols(expr, True))


def equations_text(eqs) -> str:
    return "\n".join(f"{text(e.lhs)} = {text(e.rhs)}" for e in eqs)


def equations_latex(eqs) -> str:
    body = r" \\ ".join(f"{latex(e.lhs)} &= {latex(e.rhs)}" for e in eqs)
    return r"$\begin{aligned}" + body + r"\end{aligned}$"


def derivation_text(lagrangian, steps) -> str:
    lines = [f"L = T - V = {text(lagrangian)}"]
    for st in steps:
        q = st.coordinate.func.__name__
        lines += [
            f"coordinate {q}:",
            f"  dL/d{q}'         = {text(st.dL_dqdot)}",
            f"  d/dt(dL/d{q}')   = {text(st.ddt_dL_dqdot)}",
            f"  dL/d{q}          = {text(st.dL_dq)}",
            f"  dD/d{q}'         = {text(st.dD_dqdot)}",
            f"  Q_{q}            = {text(st.Q)}",
            f"  equation: {text(st.equation.lhs)} = {text(st.equation.rhs)}",
        ]
    return "\n".join(lines)


def derivation_latex(lagrangian, steps) -> str:
    rows = [r"L &= " + latex(lagrangian)]
    for st in steps:
        q = sp.latex(sp.Symbol(st.coordinate.func.__name__))
        rows += [
            r"\frac{\partial L}{\partial \dot{%s}} &= %s" % (q, latex(st.dL_dqdot)),
            r"\frac{d}{dt}\frac{\partial L}{\partial \dot{%s}} &= %s" % (q, latex(st.ddt_dL_dqdot)),
            r"\frac{\partial L}{\partial %s} &= %s" % (q, latex(st.dL_dq)),
            r"\frac{\partial D}{\partial \dot{%s}} &= %s" % (q, latex(st.dD_dqdot)),
            r"Q_{%s} &= %s" % (q, latex(st.Q)),
            r"%s &= %s" % (latex(st.equation.lhs), latex(st.equation.rhs)),
        ]
    return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"

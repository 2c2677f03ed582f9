"""Readable text and LaTeX for every result: equations, derivations, matrices.

Derivatives of coordinates print in dot notation (x' as x_dot in text, \\dot{x} in LaTeX), the
way they are written on paper.
"""

from __future__ import annotations

import html
import unicodedata

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.printing.conventions import split_super_sub

from .symbols import t


class Printable:
    """Mixin: ``str`` is the readable form; notebooks get ``_repr_latex_``."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__}>\n{self}"

    def _repr_latex_(self) -> str:  # pragma: no cover - overridden
        return r"$\text{" + latex_text(str(self)) + "}$"


def html_table(headers, rows, caption: str | None = None, markup: bool = False) -> str:
    """A small HTML table for a notebook's ``_repr_html_`` or the report: the cells are
    escaped text, or with ``markup`` markup already (MathML); the headers are text."""
    def cell(tag, v, raw=False):
        return f"<{tag}>{v if raw else html.escape(str(v))}</{tag}>"
    head = "".join(cell("th", h) for h in headers)
    body = "".join("<tr>" + "".join(cell("td", v, markup) for v in r) + "</tr>"
                   for r in rows)
    # a caption is as wide as its table: a long one would wrap in the middle of a list
    cap = (f'<caption style="white-space: nowrap; text-align: left">'
           f"{html.escape(caption)}</caption>" if caption else "")
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def latex_text(words: str) -> str:
    """A sentence for LaTeX's text mode, its special characters escaped."""
    special = {c: "\\" + c for c in "&%$#_{}"} | {"\\": r"\textbackslash{}",
                                                  "^": r"\^{}", "~": r"\~{}"}
    return "".join(special.get(c, c) for c in words)


_GREEK = frozenset((
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "omicron", "pi", "rho", "sigma", "tau", "upsilon", "phi",
    "chi", "psi", "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma",
    "Upsilon", "Phi", "Psi", "Omega"))


def greek_letter(name: str) -> str | None:
    """The Greek letter a name spells ("theta" -> "θ", "Omega" -> "Ω"), else None."""
    if name.lower() == "lamda":
        name = name[0] + "ambda"
    if name not in _GREEK:
        return None
    case = "CAPITAL" if name[0].isupper() else "SMALL"
    return unicodedata.lookup(f"GREEK {case} LETTER {name.upper().replace('LAMBDA', 'LAMDA')}")


def latex_name(name: str) -> str:
    """A user's name as it is written on paper: one letter or a Greek letter in italics
    (theta -> \\theta), a word upright (shaft -> \\mathrm{shaft}), subscripts after '_' or
    trailing digits (theta_1, x12 -> x_{12}), "q_dot"/"q_ddot" as dot accents, and a
    network's dotted name ("motor.i", "C1.v") upright as a whole."""
    for suffix, accent in (("_ddot", r"\ddot"), ("_dot", r"\dot")):
        if name.endswith(suffix) and len(name) > len(suffix):
            return f"{accent}{{{latex_name(name[:-len(suffix)])}}}"
    if "." in name:
        return r"\mathrm{" + name.replace("_", r"\_") + "}"
    base, supers, subs = split_super_sub(name)
    out = _word(base)
    if subs:
        out += "_{" + ",".join(_word(s) for s in subs) + "}"
    if supers:
        out += "^{" + ",".join(_word(s) for s in supers) + "}"
    return out


def _word(w: str) -> str:
    if w in _GREEK or w.lower() in ("lamda",):
        return "\\" + ("lambda" if w.lower() == "lamda" else w)
    if len(w) <= 1 or w.isdigit():
        return w
    return r"\mathrm{" + w + "}"


def _derivative_order(term) -> int:
    """The highest time derivative in a term of a renamed expression (see _dot_symbols:
    q'' is the symbol "~q~2"): 2 for m q''."""
    best = 0
    for x in term.free_symbols:
        parts = x.name.split("~")
        if len(parts) == 3 and parts[0] == "" and parts[2].isdigit():
            best = max(best, int(parts[2]))
    return best


def _mul_symbol(names) -> str | None:
    """Products of single letters are written together (g l m); a word among the names
    (\\mathrm{shaft}) would run into its neighbours (k shaft read as "kshaft"), so then
    every product gets a thin space."""
    return r"\," if any(r"\mathrm{" in v for v in names.values()) else None


def _latex_sum(e, names) -> str:
    """A sum in textbook order: the highest derivative first (m q'' + c q' + k q), each
    group in SymPy's own order; each term printed on its own, so the order holds."""
    terms = sorted(e.as_ordered_terms(), key=lambda a: -_derivative_order(a))
    out = ""
    for k, term in enumerate(terms):
        body = sp.latex(term, symbol_names=names, mul_symbol=_mul_symbol(names))
        if k == 0:
            out = body
        elif body.startswith("-"):
            out += " - " + body[1:].lstrip()
        else:
            out += " + " + body
    return out


def _dot_symbols(expr, latex: bool):
    """Replace q(t), q', q'' by plain symbols named as on paper.

    For LaTeX the result is (expression, names): the symbols carry sortable private names
    (a coordinate's sort after the parameters, so that products read m \\ddot{x}, k x) and
    ``names`` maps each to its LaTeX (see :func:`latex_name`)."""
    expr = sp.sympify(expr)
    repl, names = {}, {}
    for d in expr.atoms(sp.Derivative):
        if isinstance(d.expr, AppliedUndef) and d.variables and set(d.variables) == {t}:
            order = len(d.variables)
            name = d.expr.func.__name__
            if latex:
                label = {1: r"\dot{%s}", 2: r"\ddot{%s}"}.get(order, "%s^{(" + str(order) + ")}")
                sym = sp.Symbol(f"~{name}~{order}")
                repl[d], names[sym] = sym, label % latex_name(name)
            else:
                repl[d] = sp.Symbol(name + {1: "'", 2: "''"}.get(order, f"^({order})"))
    for f in expr.atoms(AppliedUndef):
        if f.args == (t,):
            name = f.func.__name__
            if latex:
                sym = sp.Symbol(f"~{name}")
                repl[f], names[sym] = sym, latex_name(name)
            else:
                repl[f] = sp.Symbol(name)
    if not latex:
        return expr.xreplace(repl) if repl else expr
    for x in expr.free_symbols:  # the parameters and inputs by their paper names
        if isinstance(x, sp.Symbol) and x not in repl:
            names[x] = latex_name(x.name)
    return (expr.xreplace(repl) if repl else expr), names


def text(expr) -> str:
    """Compact one-line text of an expression, matrix or equation in dot notation."""
    if isinstance(expr, sp.MatrixBase):
        return sp.pretty(expr.applyfunc(lambda e: _dot_symbols(e, False)), use_unicode=True)
    return sp.sstr(_dot_symbols(expr, False))


def latex(expr) -> str:
    """LaTeX in dot notation with the names of :func:`latex_name`, sums in textbook order."""
    if isinstance(expr, sp.MatrixBase):
        pairs = [_dot_symbols(e, True) for e in expr]
        names = {k: v for _, nm in pairs for k, v in nm.items()}
        M = sp.Matrix(expr.rows, expr.cols, [e for e, _ in pairs])
        return sp.latex(M, symbol_names=names, mul_symbol=_mul_symbol(names))
    if isinstance(expr, sp.Equality):
        return f"{latex(expr.lhs)} = {latex(expr.rhs)}"
    e, names = _dot_symbols(expr, True)
    if isinstance(e, sp.Add) and any(_derivative_order(a) for a in e.args):
        return _latex_sum(e, names)
    return sp.latex(e, symbol_names=names, mul_symbol=_mul_symbol(names))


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
        q = latex_name(st.coordinate.func.__name__)
        rows += [
            r"&\text{coordinate } %s:" % q,
            r"\frac{\partial L}{\partial \dot{%s}} &= %s" % (q, latex(st.dL_dqdot)),
            r"\frac{d}{dt}\frac{\partial L}{\partial \dot{%s}} &= %s" % (q, latex(st.ddt_dL_dqdot)),
            r"\frac{\partial L}{\partial %s} &= %s" % (q, latex(st.dL_dq)),
            r"\frac{\partial D}{\partial \dot{%s}} &= %s" % (q, latex(st.dD_dqdot)),
            r"Q_{%s} &= %s" % (q, latex(st.Q)),
            r"%s &= %s" % (latex(st.equation.lhs), latex(st.equation.rhs)),
        ]
    return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"

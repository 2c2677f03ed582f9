"""A self-contained HTML report of a model file: one file, no network (MathML for the
equations, inline SVG for the plots), that a student can hand in.

Sections: the model and its parameters (values, units, descriptions), the energies, every
step of the Lagrange derivation, the equations of motion, the units check, the state
space, the equilibria (at the file's operating-point inputs), the linear model about its
[operating_point] or the first equilibrium (or the file's initial
state), its modes, its transfer functions, a Bode diagram of the first input-output pair,
and the simulated response of the file's [simulate] settings. A section that does not
apply (a state-space model has no energies) or that cannot be computed says why.
"""

from __future__ import annotations

import html
import html.entities as html_entities
import io
import re
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..contract.model import state_name
from ..core.errors import ModelError
from ..core.printing import greek_letter, html_table
from ..core.symbols import t

SECTIONS = ("model", "energies", "derivation", "equations", "units", "state-space",
            "equilibria", "linear-model", "modes", "transfer-functions", "bode", "response")


def _name(name: str, dots: int = 0) -> str:
    base, _, sub = name.partition("_")
    base = greek_letter(base) or base
    out = base + ("\u0307" if dots == 1 else "\u0308" if dots == 2 else "")
    return f"{out}_{sub}" if sub and not name.endswith(("_dot", "_ddot")) else out


def mathml(expr) -> str:
    """Presentation MathML of an expression or equation in the report's notation (dot
    accents for rates, Greek letters by name, words upright)."""
    if isinstance(expr, sp.Equality):
        return (f"<mrow>{_mathml_body(expr.lhs)}<mo>=</mo>{_mathml_body(expr.rhs)}</mrow>")
    return _mathml_body(expr)


def _order(term) -> int:
    """The highest time derivative of a coordinate in a term."""
    return max([len(d.variables) for d in sp.sympify(term).atoms(sp.Derivative)
                if isinstance(d.expr, AppliedUndef)] or [0])


def _mathml_body(expr) -> str:
    expr = sp.sympify(expr)
    if isinstance(expr, sp.Add) and any(_order(a) for a in expr.args):
        # textbook order: the highest derivative first (m q'' + c q' + k q)
        terms = sorted(expr.as_ordered_terms(), key=lambda a: -_order(a))
        out = []
        for k, term in enumerate(terms):
            neg = term.could_extract_minus_sign()
            body = _mathml_body(-term if neg else term)
            out.append(("<mo>-</mo>" if neg else "<mo>+</mo>" if k else "") + body)
        return "<mrow>" + "".join(out) + "</mrow>"
    repl = {}
    for d in expr.atoms(sp.Derivative):
        if isinstance(d.expr, AppliedUndef) and set(d.variables) == {t}:
            repl[d] = sp.Symbol(_name(d.expr.func.__name__, len(d.variables)))
    for f in expr.atoms(AppliedUndef):
        if f.args == (t,):
            repl[f] = sp.Symbol(_name(f.func.__name__))
    for s in expr.free_symbols:
        if isinstance(s, sp.Symbol) and s not in repl:
            repl[s] = sp.Symbol(_name(s.name), **{k: v for k, v in s.assumptions0.items()
                                                 if k in ("positive", "real")})
    body = sp.mathml(expr.xreplace(repl), printer="presentation")
    # named entities (&InvisibleTimes;) are HTML's, not XML's: as character references
    return re.sub(r"&([A-Za-z]+);", _entity, body)


def _entity(m) -> str:
    name = m.group(1)
    if name in ("lt", "gt", "amp", "quot", "apos"):
        return m.group(0)
    char = html_entities.html5.get(name + ";")
    return "".join(f"&#x{ord(c):x};" for c in char) if char else ""


def _eq(lhs, rhs) -> sp.Equality:
    """lhs = rhs as written (an identity such as q' = q' is kept, not evaluated to True)."""
    return sp.Eq(lhs, rhs, evaluate=False)


def _math(expr) -> str:
    return (f'<math xmlns="http://www.w3.org/1998/Math/MathML" display="block">'
            f"{mathml(expr)}</math>")


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight",
                metadata={"Date": None, "Creator": None, "Format": None, "Type": None})
    text = buf.getvalue()
    text = re.sub(r"<metadata>.*?</metadata>", "", text[text.index("<svg"):], flags=re.S)
    return re.sub(r'\s+xmlns:(dc|cc|rdf)="[^"]*"', "", text)


def _section(key: str, title: str, body: str) -> str:
    return f'<section id="{key}"><h2>{html.escape(title)}</h2>{body}</section>'


def _why(exc) -> str:
    return f"<p class='note'>{html.escape(str(exc))}</p>"


def build(model) -> str:
    """The report of a :class:`~dynsim.files.modelfile.ModelFile` as XHTML text."""
    parts = [_section("model", f"Model: {model.name}", _model(model))]
    d = model.description
    ss = eom = lin = None
    parts.append(_section("energies", "Energies", _try(lambda: _energies(d))))
    parts.append(_section("derivation", "Derivation", _try(lambda: _derivation(d))))
    try:
        eom = model.equations()
        body = "".join(_math(e) for e in eom.equations)
    except ModelError as exc:
        body = _why(exc)
    parts.append(_section("equations", "Equations of motion", body))
    parts.append(_section("units", "Units check", _try(lambda: _units(model, eom))))
    try:
        ss = model.state_space()
        rows = [_math(_eq(_rate(n, x), fk)) for n, x, fk in zip(
            ss.state_names, ss.states, ss.f, strict=True)]
        body = "<p>states " + ", ".join(html.escape(n) for n in ss.state_names) + "</p>" \
            + "".join(rows) + _jumps(ss)
    except ModelError as exc:
        body = _why(exc)
    parts.append(_section("state-space", "State space", body))
    point = dict(model.initial)
    if ss is not None:
        # the file's operating point (ModelFile.operating_inputs / operating_point): its
        # inputs, else the [simulate] inputs at t0, else 0; the sections say which
        u0, said = {u: 0.0 for u in ss.inputs}, "inputs at 0"
        try:
            u0, said = model.operating_inputs()
            eq = ss.equilibria(inputs=u0, params=model.parameters)
            rows = [[html.escape(str(k + 1)), "".join(
                _math(_eq(s, v)) for s, v in e.items())] for k, e in enumerate(eq)]
            body = html_table(["", "equilibrium"], rows, markup=True) if eq else _why(
                "no equilibria: " + eq.reason)
            if eq:
                point = {s: float(v) for s, v in eq[0].items()
                         if getattr(v, "is_number", False)}
                said_point = f"about equilibrium 1, {said}"
            else:
                said_point = f"at the [initial] state, {said}"
        except (ModelError, TypeError) as exc:
            body = _why(exc)
            said_point = f"at the [initial] state, {said}"
        parts.append(_section("equilibria", f"Equilibria ({said})", body))
        try:
            if model.operating is not None:
                point, u0, said_point = model.operating_point()
            lin = ss.linearize(x0=point, u0=u0, params=model.parameters)
            body = f"<p>{html.escape(said_point)}</p>" + "".join(
                f"<p>{k} =</p>" + _math(getattr(lin, k)) for k in "ABCD") + \
                f"<p>stability: {html.escape(lin.stability())}</p>"
        except ModelError as exc:
            body = _why(exc)
        parts.append(_section("linear-model", "Linear model", body))
    else:
        for key, title in (("equilibria", "Equilibria"), ("linear-model", "Linear model")):
            parts.append(_section(key, title, _why("no state space")))
    parts.append(_section("modes", "Modes", _try(lambda: _modes(lin))))
    parts.append(_section("transfer-functions", "Transfer functions",
                          _try(lambda: _transfer(lin))))
    parts.append(_section("bode", "Bode diagram", _try(lambda: _bode(lin))))
    parts.append(_section("response", "Simulated response", _try(lambda: _response(model))))
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .6em}"
             ".note{color:#555;font-style:italic}section{margin-bottom:2em}")
    return ('<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE html>\n'
            '<html xmlns="http://www.w3.org/1999/xhtml"><head><meta charset="utf-8"/>'
            f"<title>{html.escape(model.name)}</title><style>{style}</style></head><body>"
            f"<h1>{html.escape(model.name)}</h1>" + "".join(parts) + "</body></html>")


def _jumps(ss) -> str:
    """The events the model carries (a switch joining capacitors): where each fires and
    the state just after it, x+ in the state just before."""
    out = []
    for ev in ss.events:
        sets = "".join(_math(_eq(sp.Symbol(f"{state_name(k)}+", real=True), v))
                       for k, v in (ev.reset or {}).items())
        out.append(f"<p>at {html.escape(ev.label)}, where {_math(ev.expression)} "
                   f"{ev.sense}:</p>{sets}")
    return "".join(out)


def _rate(name: str, x):
    """The rate of a state as written on paper: q' of a coordinate q, q'' of its
    velocity, x' of a plain symbol."""
    if isinstance(x, AppliedUndef) or (isinstance(x, sp.Derivative)
                                       and isinstance(x.expr, AppliedUndef)):
        return x.diff(t)
    return sp.Symbol(name + "\u2032")


def _try(make) -> str:
    try:
        return make()
    except (ModelError, ValueError, ImportError, TypeError, AttributeError) as exc:
        return _why(exc)


def _model(model) -> str:
    rows = []
    for sym, value in model.parameters.items():
        rows.append([_math(sym), html.escape(f"{value:g}"),
                     html.escape(model.units.get(sym.name, "")),
                     html.escape(model.notes.get(sym.name, ""))])
    desc = model.document.get("description", "")
    return (f"<p>{html.escape(str(desc))}</p>" if desc else "") + \
        f"<p>kind: {html.escape(model.kind)}; file: {html.escape(model.path)}</p>" + \
        html_table(["parameter", "value", "unit", "description"], rows,
                   markup=True)


def _energies(d) -> str:
    if not hasattr(d, "T"):
        raise ModelError(f"a {type(d).__name__} model is not stated by energies")
    rows = [_math(_eq(sp.Symbol(k), v)) for k, v in (("T", d.T), ("V", d.V), ("D", d.D))
            if v != 0]
    rows += [_math(_eq(sp.Symbol(f"Q_{q.func.__name__}"), Q)) for q, Q in d.forces.items()
             if Q != 0]
    return "".join(rows)


def _derivation(d) -> str:
    if not hasattr(d, "derivation"):
        raise ModelError(f"a {type(d).__name__} model has no Lagrange derivation")
    der = d.derivation()
    out = [_math(_eq(sp.Symbol("L"), der.lagrangian))]
    for st in der:
        q = st.coordinate.func.__name__
        out.append(f"<h3>coordinate {html.escape(q)}</h3>")
        for label, e in (("∂L/∂q'", st.dL_dqdot), ("d/dt ∂L/∂q'", st.ddt_dL_dqdot),
                         ("∂L/∂q", st.dL_dq), ("∂D/∂q'", st.dD_dqdot), ("Q", st.Q)):
            out.append(f"<p>{html.escape(label.replace('q', q))} =</p>" + _math(e))
        out.append("<p>equation:</p>" + _math(st.equation))
    return "".join(out)


def _units(model, eom) -> str:
    if eom is None or not any(model.units.values()):
        raise ModelError("no units given (give units in [parameters] and [units])")
    report = model.check_units()
    items = "".join(f"<li>{html.escape(p)}</li>" for p in report.problems)
    return f"<p>{html.escape(str(report).splitlines()[0])}</p>" + (
        f"<ul>{items}</ul>" if items else "")


def _modes(lin) -> str:
    if lin is None:
        raise ModelError("no linear model")
    if not lin.is_numeric:
        raise ModelError("the linear model is symbolic")
    return lin.modes()._repr_html_()


def _transfer(lin) -> str:
    if lin is None:
        raise ModelError("no linear model")
    out = []
    for u in lin.input_names[:3]:
        for y in lin.output_names[:4]:
            G = lin.transfer_function(input=u, output=y)
            out.append(f"<p>{html.escape(y)} / {html.escape(u)}:</p>" + _math(G))
    return "".join(out) or _why("no inputs or outputs")


def _bode(lin) -> str:
    if lin is None or not lin.input_names or not lin.output_names:
        raise ModelError("no input-output pair")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-2, 3, 400)
    H = lin.frequency_response(w, input=lin.input_names[0], output=lin.output_names[0])
    if not np.any(np.abs(H) > 0):  # (no -inf dB curve: say so)
        raise ModelError(f"the transfer from {lin.input_names[0]} to {lin.output_names[0]} "
                         "is 0 at this operating point: no Bode plot")
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
    a1.semilogx(w, 20 * np.log10(np.abs(H)))
    a2.semilogx(w, np.degrees(np.unwrap(np.angle(H))))
    a1.set_ylabel("dB")
    a2.set_ylabel("deg")
    a2.set_xlabel("rad/s")
    a1.set_title(f"{lin.output_names[0]} / {lin.input_names[0]}")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    svg = _svg(fig)
    plt.close(fig)
    return svg


def _response(model) -> str:
    if "t_end" not in model.simulation:
        raise ModelError("no [simulate] t_end in the file")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = model.simulate()
    fig = res.plot()
    svg = _svg(fig)
    plt.close(fig)
    return svg + f"<p>{html.escape(repr(res))}</p>"


def write(model, path) -> Path:
    """Write the report of ``model`` to ``path`` (one self-contained .html file)."""
    path = Path(path)
    text = build(model)
    path.write_text(re.sub(r"<\?xml[^>]*\?>\n", "", text, count=1)
                    if path.suffix == ".html" else text)
    return path

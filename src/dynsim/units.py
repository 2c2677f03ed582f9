"""Units and the dimension check of derived equations.

Units are SymPy's (``sympy.physics.units``), chosen over pint because the check is
symbolic: every term of an equation is a product of symbols whose dimensions combine by
SymPy's own dimension algebra (the SI dimension system's ``get_dimensional_dependencies``),
with no new dependency and no numbers involved; pint works on numeric quantities. A unit
is written as text ("kg", "N*m*s", "m/s**2") and read by the model files' whitelist
parser over the names of :data:`UNITS`.

The check (:func:`check_units`): each symbol gets the dimension of its unit (a coordinate
q(t) that of q, its n-th time derivative that over time^n; numbers and angles in rad are
dimensionless), sums must add like dimensions, the arguments of sin, cos, exp, log, ... and
exponents must be dimensionless, and every term of each equation lhs = rhs must have the
dimension of the first. A term that does not is named with its equation's coordinate.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.physics import units as u
from sympy.physics.units.systems.si import SI, dimsys_SI

from .errors import ModelError
from .expressions import parse
from .printing import text
from .symbols import t

UNITS = {name: getattr(u, name) for name in (
    "m", "kg", "s", "A", "K", "mol", "cd", "rad", "deg", "N", "J", "W", "Pa", "V", "ohm",
    "H", "F", "C", "T", "Wb", "Hz", "g", "mm", "cm", "km", "ms", "us", "ns", "minute",
    "hour", "kW", "mW", "kPa", "bar", "liter", "degree", "percent") if hasattr(u, name)}
UNITS.update({"Nm": u.N * u.m, "sec": u.s, "mA": u.A / 1000, "kV": 1000 * u.V,
              "mV": u.V / 1000, "kN": 1000 * u.N, "mH": u.H / 1000, "uF": u.F / 10**6,
              "nF": u.F / 10**9, "rpm": 2 * sp.pi * u.rad / u.minute})


def unit(text_or_unit, where=None):
    """A unit from its text ("N*m/s") or a ``sympy.physics.units`` expression; "" or
    "1" is dimensionless."""
    if isinstance(text_or_unit, sp.Expr) and not isinstance(text_or_unit, sp.Symbol):
        return text_or_unit
    if text_or_unit in ("", "1", None):
        return sp.S.One
    return parse(str(text_or_unit), UNITS, where)


def dimension(unit_expr) -> dict:
    """The SI dimensional dependencies of a unit ({mass: 1, length: 2, time: -2})."""
    expr = sp.sympify(unit_expr)
    dims = expr.subs({q: SI.get_quantity_dimension(q) for q in expr.atoms(u.Quantity)})
    try:
        return dict(dimsys_SI.get_dimensional_dependencies(dims))
    except (TypeError, ValueError) as exc:
        raise ModelError(f"the unit {expr} has no dimension: {exc}") from None


_SI_BASE = [u.m, u.kg, u.s, u.A, u.K, u.mol, u.cd, u.rad]  # (angles in radians)


def si_magnitude(value):
    """The number a value with units stands for in SI base units (50 cm -> 0.5, 3 km/h ->
    0.8333...), the units the equations are taken in; a plain value is returned as it is.
    A value whose units do not reduce to base units (an unknown quantity) is an error."""
    if not (isinstance(value, sp.Expr) and value.atoms(u.Quantity)):
        return value
    converted = u.convert_to(value, _SI_BASE)
    magnitude = converted.subs({b: 1 for b in _SI_BASE})
    if magnitude.atoms(u.Quantity) or not magnitude.is_number:
        raise ModelError(f"the value {value} does not reduce to SI base units")
    return float(magnitude)


@dataclass
class UnitsCheck:
    """What :func:`check_units` found: ``problems`` (empty when every term agrees) and the
    dimension of each equation."""

    problems: list = field(default_factory=list)
    dimensions: list = field(default_factory=list)

    def __bool__(self) -> bool:
        return not self.problems

    def __str__(self) -> str:
        if not self.problems:
            return "units: every term of every equation agrees"
        return "units:\n" + "\n".join(f"  {p}" for p in self.problems)


def _show(dims: dict) -> str:
    """A dimension in words: "length mass time^-2"."""
    return " ".join(name if p == 1 else f"{name}^{p}" for name, p in _key(dims)) \
        or "dimensionless"


class _Dims:
    """The dimension (a dict) of an expression, given the dimension of each symbol."""

    def __init__(self, of_symbol: Mapping, t):
        self.of, self.t = of_symbol, t

    def __call__(self, e) -> dict:
        if e.is_Number or e in (sp.pi, sp.E):
            return {}
        if isinstance(e, sp.Derivative):
            base = self(e.expr)
            n = sum(c for v, c in e.variable_count if v == self.t)
            return _mul(base, {_time(): -n}) if n else base
        if isinstance(e, AppliedUndef) or isinstance(e, sp.Symbol):
            if e not in self.of:
                raise ModelError(f"{text(e)} has no unit: give it one (a parameter's unit, "
                                 f"or {text(e)} = \"...\" in a model file's [units] table)")
            return self.of[e]
        if isinstance(e, sp.Mul):
            out: dict = {}
            for a in e.args:
                out = _mul(out, self(a))
            return out
        if isinstance(e, sp.Pow):
            base, exp = self(e.base), e.exp
            if self(exp):
                raise _Mismatch(f"the exponent {text(exp)} has a dimension")
            if not exp.is_number:
                if base:
                    raise _Mismatch(f"{text(e.base)} with a dimension is raised to "
                                    f"{text(exp)}")
                return {}
            return {k: v * exp for k, v in base.items()}
        if isinstance(e, sp.Add):
            dims = [self(a) for a in e.args]
            first = dims[0]
            for a, d in zip(e.args[1:], dims[1:], strict=True):
                if d != first:
                    raise _Mismatch(f"{text(a)} ({_show(d)}) is added to {text(e.args[0])} "
                                    f"({_show(first)})")
            return first
        if isinstance(e, sp.Abs | sp.Min | sp.Max | sp.Piecewise):
            args = e.args if not isinstance(e, sp.Piecewise) else [c[0] for c in e.args]
            return self(sp.Add(*args, evaluate=False)) if len(args) > 1 else self(args[0])
        if isinstance(e, sp.Function):  # sin, cos, exp, log, sign, ...
            for a in e.args:
                if self(a):
                    raise _Mismatch(f"the argument of {type(e).__name__}, {text(a)}, has the "
                                    f"dimension {_show(self(a))}; it must be dimensionless")
            return {}
        raise ModelError(f"the dimension of {text(e)} cannot be read")


class _Mismatch(ModelError):
    pass


def _key(dims: dict) -> tuple:
    """A comparable form of a dimension: (base name, exponent) pairs, zeros dropped."""
    out = {}
    for k, v in dims.items():
        name = str(k).replace("Dimension(", "").rstrip(")").split(",")[0].strip()
        out[name] = out.get(name, 0) + sp.nsimplify(v)
    return tuple(sorted((k, v) for k, v in out.items() if v != 0))


def _time():
    return u.time


def _mul(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = out.get(k, 0) + v
        if out[k] == 0:
            del out[k]
    return out


def check_units(equations, units: Mapping, coordinates=None) -> UnitsCheck:
    """Check that every term of every equation lhs = rhs has one dimension (see the module
    docstring). ``units`` maps symbols or coordinates (or their names) to units (text or
    ``sympy.physics.units``); ``coordinates`` names the equations (equation i is that of
    coordinate i). Returns a :class:`UnitsCheck`, truthy when every term agrees."""
    of = {}
    names = {}
    for eq in equations:
        for x in sp.sympify(eq.lhs - eq.rhs).atoms(sp.Symbol, AppliedUndef):
            names[str(x.func) if isinstance(x, AppliedUndef) else x.name] = x
    for key, value in dict(units).items():
        obj = names.get(key) if isinstance(key, str) else key
        if obj is None:
            continue
        of[obj] = dimension(unit(value))
    dims = _Dims(of, t)
    report = UnitsCheck()
    for i, eq in enumerate(equations):
        label = (f"the equation of {text(coordinates[i])}" if coordinates is not None
                 else f"equation {i + 1}")
        terms = [*sp.Add.make_args(sp.expand(eq.lhs)), *sp.Add.make_args(sp.expand(eq.rhs))]
        terms = [a for a in terms if a != 0]
        found = []
        for term in terms:
            try:
                found.append((term, dims(term)))
            except _Mismatch as exc:
                report.problems.append(f"{label}: in the term {text(term)}, {exc}")
        # the dimension most terms share is the equation's; each other term is named
        keys = [_key(d) for _, d in found]
        if found:
            ref = max(dict.fromkeys(keys), key=keys.count)
            ref_term, ref_dim = found[keys.index(ref)]
            for (term, d), key in zip(found, keys, strict=True):
                if key != ref:
                    report.problems.append(
                        f"{label}: the term {text(term)} is {_show(d)}, but the others (such "
                        f"as {text(ref_term)}) are {_show(ref_dim)}")
            report.dimensions.append(ref_dim)
        else:
            report.dimensions.append({})
    return report

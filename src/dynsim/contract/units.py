"""Units and the dimension check of derived equations.

Units are SymPy's (``sympy.physics.units``), chosen over pint because the check is
symbolic: every term of an equation is a product of symbols whose dimensions combine by
SymPy's own dimension algebra (the SI dimension system's ``get_dimensional_dependencies``),
with no new dependency and no numbers involved; pint works on numeric quantities. A unit
is written as text ("kg", "N*m*s", "m/s**2") and read by the model files' whitelist
parser over the names of :func:`_si`'s ``units``.

The check (:func:`check_units`): each symbol gets the dimension of its unit (a coordinate
q(t) that of q, its n-th time derivative that over time^n; numbers and angles in rad are
dimensionless), sums must add like dimensions, the arguments of sin, cos, exp, log, ... and
exponents must be dimensionless, and every term of each equation lhs = rhs must have the
dimension of the first. A term that does not is named with its equation's coordinate.
"""

from __future__ import annotations

import ast
import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace

import sympy as sp
from sympy.core.function import AppliedUndef

from ..core.errors import ModelError
from ..core.expressions import ExpressionError, parse
from ..core.printing import text
from ..core.symbols import t


@functools.cache
def _si() -> SimpleNamespace:
    """sympy.physics.units and its SI system, imported on first use (a fifth of a second:
    a model without units never pays it); ``units`` are the unit names a text may use."""
    from sympy.physics import units as u
    from sympy.physics.units.systems.si import SI, dimsys_SI

    names = {name: getattr(u, name) for name in (
        "m", "kg", "s", "A", "K", "mol", "cd", "rad", "deg", "N", "J", "W", "Pa", "V", "ohm",
        "H", "F", "C", "T", "Wb", "Hz", "g", "mm", "cm", "km", "ms", "us", "ns", "minute",
        "hour", "kW", "mW", "kPa", "bar", "liter", "degree", "percent") if hasattr(u, name)}
    names.update({"Nm": u.N * u.m, "sec": u.s, "mA": u.A / 1000, "kV": 1000 * u.V,
                  "mV": u.V / 1000, "kN": 1000 * u.N, "mH": u.H / 1000, "uF": u.F / 10**6,
                  "nF": u.F / 10**9, "rpm": 2 * sp.pi * u.rad / u.minute})
    return SimpleNamespace(u=u, SI=SI, dimsys=dimsys_SI, units=names,
                           base=[u.m, u.kg, u.s, u.A, u.K, u.mol, u.cd, u.rad])  # (radians)


def _has_quantity(value) -> bool:
    """``value`` holds a sympy.physics.units quantity (none can before that module is
    imported: then it is not asked for)."""
    return (isinstance(value, sp.Expr) and "sympy.physics.units" in sys.modules
            and bool(value.atoms(_si().u.Quantity)))


def unit(text_or_unit, where=None):
    """A unit from its text ("N*m/s") or a ``sympy.physics.units`` expression; "" or
    "1" is dimensionless."""
    if isinstance(text_or_unit, sp.Expr) and not isinstance(text_or_unit, sp.Symbol):
        return text_or_unit
    if text_or_unit in ("", "1", None):
        return sp.S.One
    text_ = str(text_or_unit)
    try:
        return parse(text_, _si().units, where)
    except ExpressionError:
        unknown = sorted(_plain_names(text_) - set(_si().units))
        if not unknown:
            raise
    spot = f"{where.at()}: " if where is not None else ""
    raise ModelError(f"{spot}unknown unit {unknown[0]} (in {text_!r}); the units are "
                     f"{', '.join(sorted(_si().units, key=str.lower))}, combined with * / **")


def _plain_names(text_: str) -> set[str]:
    """The names a unit's text uses as values (not as called functions)."""
    try:
        tree = ast.parse(text_.strip(), mode="eval")
    except (SyntaxError, ValueError):
        return set()
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and id(n) not in called}


def dimension(unit_expr) -> dict:
    """The SI dimensional dependencies of a unit ({mass: 1, length: 2, time: -2})."""
    expr = sp.sympify(unit_expr)
    si = _si()
    dims = expr.subs({q: si.SI.get_quantity_dimension(q) for q in expr.atoms(si.u.Quantity)})
    try:
        return dict(si.dimsys.get_dimensional_dependencies(dims))
    except (TypeError, ValueError) as exc:
        raise ModelError(f"the unit {expr} has no dimension: {exc}") from None


def si_magnitude(value):
    """The number a value with units stands for in SI base units (50 cm -> 0.5, 3 km/h ->
    0.8333...), the units the equations are taken in; a plain value is returned as it is.
    A value whose units do not reduce to base units (an unknown quantity) is an error."""
    if not _has_quantity(value):
        return value
    si = _si()
    converted = si.u.convert_to(value, si.base)
    magnitude = converted.subs({b: 1 for b in si.base})
    if magnitude.atoms(si.u.Quantity) or not magnitude.is_number:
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
    return _si().u.time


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


# ------------------------------------------------------- units of a model's signals --
#: Named units shown for a derived signal's dimension, in this order of preference
#: (a torque and an energy share N*m; anything else is written in base units).
_NAMED = ["N", "N*m", "W", "V", "A", "ohm", "Pa", "H", "F", "C", "Wb", "m/s", "rad/s"]


def unit_text(dims: dict) -> str:
    """A unit for a dimension: a named one (N, V, ...) when it matches, else base units
    ("kg*m**2/s**3"); "" for dimensionless."""
    key = _key(dims)
    if not key:
        return ""
    for name in _NAMED:
        if _key(dimension(unit(name))) == key:
            return name
    base = {"length": "m", "mass": "kg", "time": "s", "current": "A", "temperature": "K",
            "amount_of_substance": "mol", "luminous_intensity": "cd", "angle": "rad"}
    num = [f"{base.get(k, k)}" + (f"**{v}" if v != 1 else "") for k, v in key if v > 0]
    den = [f"{base.get(k, k)}" + (f"**{-v}" if v != -1 else "") for k, v in key if v < 0]
    return "*".join(num or ["1"]) + ("/" + ("*".join(den) if len(den) == 1
                                            else "(" + "*".join(den) + ")") if den else "")


def base_of(name: str) -> tuple[str, int]:
    """A state's coordinate and its number of time derivatives ("x_dot" -> ("x", 1))."""
    dots = 0
    while name.endswith("_dot"):
        name, dots = name[:-4], dots + 1
    return name, dots


def per_second(text_unit: str, dots: int) -> str:
    if not text_unit or not dots:
        return text_unit
    return f"({text_unit})/s" if dots == 1 else f"({text_unit})/s**{dots}"


def declared_units(units: Mapping, known: Mapping[str, object], where: str = "units") -> dict:
    """Check a model's declared units: ``units`` maps names (or symbols, coordinates) of
    ``known`` to unit text or ``sympy.physics.units`` expressions; the result maps names to
    text. An unknown name or an unreadable unit is an error naming it."""
    out = {}
    for key, value in dict(units).items():
        name = key if isinstance(key, str) else (
            key.func.__name__ if isinstance(key, AppliedUndef) else str(key))
        if name not in known:
            raise ModelError(f"{where} gives a unit for {name!r}, which is not a parameter, "
                             f"coordinate, state or input of the model; those are "
                             f"{', '.join(sorted(known))}")
        try:
            unit(value)
        except ModelError as exc:
            why = str(exc).split(" (declare")[0].replace("<string>: ", "")
            raise ModelError(f"{where}: the unit of {name}, {value!r}, cannot be read: "
                             f"{why}") from None
        out[name] = str(value) if not isinstance(value, sp.Expr) else sp.sstr(value)
    return out


def signal_units(states: list[str], inputs: list[str], outputs: Mapping[str, object],
                 declared: Mapping[str, str]) -> dict[str, str]:
    """The unit of each state, input and output: a coordinate's declared unit, its
    velocity's per second; an output's from its expression's dimension, when every symbol
    in it has a unit; "" where nothing is declared."""
    out = {}
    for name in [*states, *inputs]:
        base, dots = base_of(name)
        out[name] = per_second(declared.get(base, ""), dots)
    for name, expr in outputs.items():
        if out.get(name):
            continue
        base, dots = base_of(name)
        if declared.get(base):
            out[name] = per_second(declared[base], dots)
            continue
        out[name] = _expression_unit(expr, declared)
    return out


def _expression_unit(expr, declared: Mapping[str, str]) -> str:
    """The unit of an output expression from the declared units of its symbols, or ""."""
    of = {}
    expr = sp.sympify(expr)
    for x in expr.atoms(sp.Symbol, AppliedUndef):
        name = x.func.__name__ if isinstance(x, AppliedUndef) else x.name
        if x == t:
            of[x] = {_time(): 1}
            continue
        base, dots = base_of(name)
        if not declared.get(base):
            return ""
        of[x] = _mul(dimension(unit(declared[base])), {_time(): -dots} if dots else {})
    try:
        return unit_text(_Dims(of, t)(expr))
    except ModelError:  # (an inconsistent output is check_units's to report)
        return ""


def check_value(what: str, value, declared: str | None) -> None:
    """A value given with units (``10 * units.cm``) must have the dimension of the unit its
    name is declared in; a plain number is taken in that unit's SI base units."""
    if not declared or not _has_quantity(value):
        return
    have = value.subs({s: 1 for s in value.free_symbols - value.atoms(_si().u.Quantity)})
    if _key(dimension(have)) != _key(dimension(unit(declared))):
        raise ModelError(f"{what} is {value}, which is {_show(dimension(have))}, but it is "
                         f"declared in {declared} ({_show(dimension(unit(declared)))}): give "
                         f"it in {declared} or a unit of that dimension")

"""Generate the C source of one model: right-hand side, Jacobian, outputs, events, inputs.

The model E(x) x' = phi(x, u, t) is printed with common subexpressions shared (SymEngine's
cse) and joined to the integrators of ``csrc/solvers.c`` in one translation unit, so the
compiler inlines the model into the whole integration loop.

Non-smooth functions of the dynamics (the right-hand side phi and the mass matrix E alike)
become *modes*: sign(z) -> m_k, |z| -> m_k z, Heaviside(z, h0) -> (1 + m_k)/2 +
(h0 - 1/2)(1 - m_k^2), Max/Min and Piecewise conditions a > b -> (m_k > 0), a >= b ->
(m_k >= 0) (and < , <= alike), with z (or a - b) a switching surface g_k = 0. Off the
surfaces m_k = sign(g_k) = +-1 and every rewrite equals the original function; on a surface
m_k = 0 gives each function its own value there (sign(0) = 0, Heaviside(0, h0) = h0, and a
condition holds there exactly when it is inclusive), which is what the solver's start on a
repelling surface is decided by (csrc/solvers.c, decide_surface). Between surfaces the
mode is held, so the integrator never evaluates across a kink; at a crossing the simulator
decides the new mode from the rates ``model_srate`` generated here (dg_k/dt along the
motion), or slides on the surface (Filippov). ``Eq(z, 0)`` reads the flag m[NG + k] "held
on surface k". Floor and ceiling are held integers, and the quantities the simulator holds
(:class:`dynsim.core.symbols.Held`: a relay's output, a contact's force, a play operator's
output) are surfaces of their own kinds (``_Printer.held``). Outputs read the dynamics'
modes, so a stuck contact reports the force that holds it.
"""

from __future__ import annotations

import heapq
import math
import re
import sys
from dataclasses import dataclass, field
from fractions import Fraction
from importlib import resources

import numpy as np
import scipy.sparse as sps
import symengine as se
import sympy as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ..contract.model import contract_of
from ..core.algebra import _minmax_piecewise, compact, diff
from ..core.compat import Constant, PyFunction, RealMPFR, is_undefined_function
from ..core.errors import ModelError
from ..core.signals import Signal
from ..core.symbols import Held, Input, Multiplier, t
from .abi import SurfaceKind, c_header

_NONSMOOTH = re.compile(r"\b(Abs|abs|sign|Heaviside|Piecewise|Max|Min|max|min|floor|ceiling)\(")

# The functions that reach the C printer, by SymEngine class: each prints as the C99/libm
# function with the same mathematical definition (sec -> 1/cos, gamma -> tgamma, ceiling ->
# ceil, Abs -> fabs, Max -> fmax, ...). Matching is by class, never by name, so an undefined
# sympy.Function('erf') or SymPy's spherical Bessel jn is never bound to a C function that
# only shares its name. Everything else is refused before any C is written.
_C_FUNCTIONS = frozenset({
    "sin", "cos", "tan", "sec", "csc", "cot", "asin", "acos", "atan", "asec", "acsc", "acot",
    "atan2", "sinh", "cosh", "tanh", "csch", "sech", "coth", "asinh", "acosh", "atanh",
    "acsch", "asech", "acoth", "log", "gamma", "erf", "erfc", "floor", "ceiling", "Abs",
    "sign", "Max", "Min", "Piecewise",
})
_PRINTED_EXACTLY = 10**15  # SymEngine's C printer writes 15 significant digits
_C_INT = 2**31          # integer literals up to this are int in C on every platform
_LITERAL = re.compile(r"^-?[0-9]")  # names of the literal symbols below (no C name starts so)


@dataclass
class ModelCode:
    """The C source of a model and what the runner needs to feed it."""

    source: str
    jacobian_source: str  # the Jacobian's own unit; with equations_source, the others
    nx: int
    nu: int
    np: int
    ny: int
    ng: int
    nev: int
    parameters: list
    surfaces: list = field(default_factory=list)
    # per surface: its kind (0 plain, 1 relay, 2 contact rate, 3 contact gap) and the part
    kinds: list = field(default_factory=list)
    labels: list = field(default_factory=list)
    # a large model's equations and outputs in a unit of their own (build.py compiles the
    # units in parallel); "" keeps them in the main unit, where the solvers inline them
    equations_source: str = ""
    # the inputs that switching surfaces or events depend on (simulate bounds the step by
    # their periods, so that a crossing driven by a fast input is not stepped over)
    watched_inputs: list = field(default_factory=list)

    @property
    def abi(self) -> dict:
        """The shape the compiled library must report (see ``dynsim_abi`` in the source)."""
        return {"nx": self.nx, "nu": self.nu, "np": self.np, "ny": self.ny, "ng": self.ng,
                "nev": self.nev}


def _c_array(name: str, values) -> str:
    arr = np.asarray(values, dtype=float)
    def fmt(v):
        return repr(float(v))
    if arr.ndim == 1:
        body = ", ".join(fmt(v) for v in arr)
        return f"static const double {name}[{arr.size}] = {{{body}}};"
    rows = ", ".join("{" + ", ".join(fmt(v) for v in row) + "}" for row in arr)
    return f"static const double {name}[{arr.shape[0]}][{arr.shape[1]}] = {{{rows}}};"


def tableaux() -> str:
    """Method coefficients, taken from SciPy's own tables (the reference implementation).

    They are written once into csrc/tableaux.h (importing scipy.integrate costs 0.3 s at
    start-up); tests/numeric check that the header still equals this text.
    """
    from scipy.integrate._ivp import dop853_coefficients as d8
    from scipy.integrate._ivp import radau
    from scipy.integrate._ivp.rk import RK45

    lines = [
        _c_array("RK5_A", RK45.A), _c_array("RK5_B", RK45.B), _c_array("RK5_C", RK45.C),
        _c_array("RK5_E", RK45.E), _c_array("RK5_P", RK45.P),
        _c_array("RK8_A", d8.A), _c_array("RK8_B", d8.B), _c_array("RK8_C", d8.C),
        _c_array("RK8_E3", d8.E3), _c_array("RK8_E5", d8.E5), _c_array("RK8_D", d8.D),
        _c_array("RAD_T", radau.T), _c_array("RAD_TI", radau.TI), _c_array("RAD_P", radau.P),
        _c_array("RAD_C", radau.C), _c_array("RAD_E", radau.E),
        f"#define RAD_MUR {float(radau.MU_REAL)!r}",
        f"#define RAD_MUC_RE {float(np.real(radau.MU_COMPLEX))!r}",
        f"#define RAD_MUC_IM {float(np.imag(radau.MU_COMPLEX))!r}",
        f"#define RAD_MAXIT {int(radau.NEWTON_MAXITER)}",
    ]
    return "\n".join(lines)


_PRELUDE = r"""
#include <math.h>
/* the side a held mode is on (a relay high, a contact pushing, a play operator engaged) */
#define HI(k) (m[k] > 0 ? 1.0 : 0.0)
#define LO(k) (m[k] < 0 ? 1.0 : 0.0)
#define MID(k) (m[k] == 0 ? 1.0 : 0.0)
typedef double (*input_cb_t)(int k, double t);
__attribute__((unused)) static double Heaviside(double x, double h) {
    return x > 0 ? 1.0 : (x < 0 ? 0.0 : h);
}
__attribute__((unused))
static double dynsim_table(double t, const double *ts, const double *vs, int n) {
    if (t <= ts[0]) return vs[0];
    if (t >= ts[n - 1]) return vs[n - 1];
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) { int mid = (lo + hi) / 2; if (ts[mid] <= t) lo = mid; else hi = mid; }
    return vs[lo] + (vs[hi] - vs[lo]) * (t - ts[lo]) / (ts[hi] - ts[lo]);
}
"""


_JRHS_SIGNATURE = (
    "__attribute__((visibility(\"hidden\"))) void model_jrhs(double t, const double *x, "
    "const double *u, const double *p, const double *m, const double *f, double *J)"
)


#: numbers per surface in the modes recorded at each point: the mode and a held value
MODE_WORD = 2


class _Printer:
    """Names of the C variables standing for the model's symbols."""

    def __init__(self, model, parameters):
        table = model.table
        self.sub = {}
        for i, x in enumerate(model.x):
            self.sub[x] = se.Symbol(f"x[{i}]")
        for j, u in enumerate(model.u):
            self.sub[u] = se.Symbol(f"u[{j}]")
        for k, p in enumerate(parameters):
            self.sub[table.backend_of(p)] = se.Symbol(f"p[{k}]")
        self.sub[table.time] = se.Symbol("t")
        self.table = table
        self.surfaces: list = []
        # per surface: its kind (SK_* in csrc/solvers.c) and the mode it starts in
        self._register = True  # new surfaces are registered (not while printing outputs)
        self.kinds: dict[int, int] = {}
        self.initial: dict[int, int] = {}
        # contacts: the gap surface's rate surface, its restitution, the part's name
        self.links: dict[int, int] = {}
        self.restitution: dict[int, object] = {}  # or a play operator's width
        self.memory0: dict[int, object] = {}      # a play operator's initial output
        self._floors: dict = {}                   # z -> the held floor(z)
        self.labels: dict[int, str] = {}
        # C name -> the user's name, to show expressions in the user's terms in errors
        self.rev = {}
        for k, v in self.sub.items():
            user = table.user_of(k)
            self.rev[v] = se.Symbol(str(user if user is not None else k))
        for i, name in enumerate(model.state_names):  # x_dot rather than Derivative(x(t), t)
            self.rev[se.Symbol(f"x[{i}]")] = se.Symbol(name)
        self._by_name = {str(k): str(v) for k, v in self.sub.items()}
        self._atoms = None

    def c(self, e):
        """Backend expression -> SymEngine over the C names (modes not yet introduced)."""
        e = se.sympify(e)
        if isinstance(e, se.Number):  # most mass-matrix and Jacobian entries: no symbols
            return e
        # the substitution of the symbols it holds only: xreplace with the whole table
        # (every state and parameter) costs O(model) per expression
        opaque = e.atoms(PyFunction)  # (free_symbols does not enter these)
        if opaque:
            out = e.xreplace(self.sub)
        else:
            if self._atoms is None:  # registered atoms that are not symbols: few
                self._atoms = {k: v for k, v in self.sub.items()
                               if not isinstance(k, se.Symbol)}
            out = e.xreplace({**self._atoms, **{s: self.sub[s] for s in e.free_symbols
                                                 if s in self.sub}})
        if opaque or out.atoms(PyFunction):
            # SymEngine keeps some SymPy functions (Heaviside, DiracDelta, besselj, ...) as
            # opaque objects that xreplace does not enter: substitute inside them in SymPy.
            s = sp.sympify(e)
            repl = {a: sp.Symbol(name) for a in s.free_symbols
                    if (name := self._c_name_of(a)) is not None}
            out = se.sympify(s.xreplace(repl))
        return out

    def _c_name_of(self, a) -> str | None:
        """The C name of a SymPy symbol: by its backend name, or as a registered user atom."""
        name = self._by_name.get(a.name)
        if name is None:
            try:
                name = self._by_name.get(str(self.table.backend_of(a)))
            except (KeyError, AttributeError, TypeError):
                return None
        return name

    def show(self, e) -> str:
        """An expression over the C names, written in the user's names."""
        try:
            return str(se.sympify(e).xreplace(self.rev))
        except Exception:  # showing must never hide the error it is part of
            return str(e)

    def check_symbols(self, exprs, what: str):
        allowed = {str(v) for v in self.sub.values()}
        allowed |= {f"m[{k}]" for k in range(len(self.surfaces))}
        allowed |= {f"m[NG+{k}]" for k in range(len(self.surfaces))}
        allowed |= {f"{f}({k})" for k in range(len(self.surfaces))
                    for f in ("HI", "LO", "MID", "MEM")}
        for e in exprs:
            for s in e.free_symbols:
                name = str(s)
                if (name in allowed or name.startswith("f[") or _LITERAL.match(name)
                        or s == _NO_LAW):
                    continue
                if name in self._by_name:  # a model symbol left unsubstituted
                    raise ModelError(
                        f"{what} contains {name} inside a function that dynsim cannot "
                        f"translate to C ({self.show(e)}): rewrite that function, e.g. "
                        "Heaviside as Piecewise"
                    )
                user = self.table.user_of(s)
                shown = user if user is not None else name
                raise ModelError(
                    f"{what} contains {shown}, which is neither a state, an input nor a "
                    "parameter of this model"
                )

    # -- constants and functions -----------------------------------------------------------
    def ready(self, e, what: str):
        """``e`` with every number and function in a form C evaluates exactly as SymPy means.

        Numbers C would misread become symbols named by their correctly rounded double
        literal (17 significant digits, ``repr``): integers beyond 2**31 (a C integer literal
        beyond 64 bits is truncated), rationals p/q with p or q of 16 digits or more
        (SymEngine prints them with 15, or as inf/inf), every float (also printed with 15
        digits), pi, E and the other named constants. A function is kept only if its class
        is in _C_FUNCTIONS; one of numbers alone (SymPy's jn(0, 2)) is evaluated by SymPy;
        any other is a ModelError naming it and ``what``.
        """
        e = se.sympify(e)
        kinds = (se.Derivative, se.Subs, se.Function, se.Number, Constant, se.Pow)
        atoms = e.atoms(*kinds)  # one traversal: this runs on every Jacobian entry
        # floor and ceiling are constant between their jumps: SymEngine leaves their
        # derivative (in the Jacobian) unevaluated, and it is 0 wherever it exists
        steps = {d: se.Integer(0) for d in atoms if isinstance(d, se.Derivative)
                 and type(d.args[0]).__name__ in ("floor", "ceiling")}
        if steps:
            e = e.xreplace(steps)
            atoms = e.atoms(*kinds)
        repl = {}
        for a in atoms:
            if isinstance(a, se.Derivative | se.Subs):
                raise ModelError(
                    f"{what} contains the unevaluated {self.show(a)}, which compiled code "
                    f"cannot evaluate: {self.show(e)}"
                )
        self.check_piecewise(atoms, what)
        # a Piecewise whose last value is nan has no law outside its conditions on purpose
        # (a switched circuit with no consistent mode there, joined.join_modes): C's NAN,
        # so that the run stops where the state gets there
        guards = {f: se.Piecewise(*[(f.args[k], f.args[k + 1])
                                    for k in range(0, len(f.args) - 2, 2)], (_NO_LAW, se.true))
                  for f in atoms if isinstance(f, se.Piecewise) and f.args[-2] == se.nan}
        if guards:
            e = e.xreplace(guards)
            atoms = e.atoms(*kinds)
        for f in atoms:
            if (not isinstance(f, se.Function) or type(f).__name__ in _C_FUNCTIONS
                    or _is_heaviside(f)):
                continue
            if not f.free_symbols:
                value = _constant_value(f)
                if value is not None:
                    repl[f] = _literal(value, self.show(f), what)
                    continue
            raise ModelError(self._unsupported(f, e, what))
        # z**(1/3) is SymPy's principal cube root, complex (so NaN here) for z < 0, as trim
        # and linearize read it; SymEngine would print C's real cbrt(z) and simulate a
        # different model there. pow() keeps the meaning (sympy.real_root is the real one).
        # (the functions just evaluated go first: a third inside one goes with it)
        thirds = {p: se.Pow(p.args[0], _THIRD) for p in atoms
                  if isinstance(p, se.Pow) and p.args[1] == se.Rational(1, 3)}
        if repl or thirds:  # numbers inside the functions just evaluated are gone with them
            e = e.xreplace(repl).xreplace(thirds)
            atoms = e.atoms(se.Number, Constant)
            repl = {}
        for n in atoms:
            if isinstance(n, se.Number):
                lit = self._number(n, what, e)
                if lit is not None:
                    repl[n] = lit
            elif isinstance(n, Constant):
                repl[n] = _literal(float(n), str(n), what)
        return e.xreplace(repl) if repl else e

    def check_piecewise(self, atoms, what: str) -> None:
        """Every Piecewise among ``atoms`` has a last branch (value, True)."""
        for f in atoms:
            if isinstance(f, se.Piecewise) and f.args[-1] != se.true:
                raise ModelError(
                    f"{what} contains a Piecewise without an 'otherwise' branch, so it has "
                    f"no value outside its conditions: add a last branch (value, True) to "
                    f"{self.show(f)}"
                )

    def _number(self, n, what, e):
        """The literal replacing number ``n``, or None where SymEngine prints it exactly."""
        if isinstance(n, se.Integer):
            v = int(n)
            return None if abs(v) <= _C_INT else _literal(_to_float(v, n, what), str(n), what)
        if isinstance(n, se.Rational):
            p, q = int(n.p), int(n.q)
            if abs(p) < _PRINTED_EXACTLY and q < _PRINTED_EXACTLY:
                # p.0/q.0 (or sqrt, cbrt for exponents 1/2, 1/3): both exact doubles, and
                # IEEE division rounds correctly
                return None
            return _literal(_to_float(Fraction(p, q), n, what), str(n), what)
        if isinstance(n, se.RealDouble | RealMPFR):
            return _literal(float(n), str(n), what)
        kind = {"NaN": "nan (an undefined value, e.g. 0/0 or a parameter set to nan)",
                "Infinity": "oo (infinity)", "NegativeInfinity": "-oo (infinity)",
                "ComplexInfinity": "zoo (complex infinity, e.g. a division by zero)"}.get(
                    type(n).__name__, f"the complex number {n}")
        raise ModelError(
            f"{what} contains {kind}, which a simulation cannot integrate: {self.show(e)}; "
            "check the values given to subs() and the parameters"
        )

    def _unsupported(self, f, e, what) -> str:
        name = f.get_name() if hasattr(f, "get_name") else type(f).__name__
        shown, whole = self.show(f), self.show(e)
        if is_undefined_function(f):
            known = getattr(sp, name, None)
            hint = (f"; for the mathematical function write sympy.{name}(...), which is "
                    "bound to its own definition" if isinstance(known, type)
                    and issubclass(known, sp.Function) else "")
            return (
                f"{what} contains {shown}, an undefined function (made with sympy.Function) "
                f"that has no formula, so it cannot be compiled: {whole}. Replace it with "
                f"an expression or a parameter{hint}"
            )
        return (
            f"{what} contains {shown}, and C's maths library has no {name}: the model cannot "
            f"be compiled ({whole}). The functions that can be simulated are "
            "sin, cos, tan, sec, csc, cot and their inverses, the hyperbolic functions, exp, "
            "log, sqrt and powers, atan2, gamma, erf, erfc, floor, ceiling, Abs, sign, Max, Min, "
            "Heaviside and Piecewise; replace it with one of those or an approximation"
        )

    # -- modes -----------------------------------------------------------------------------
    def held(self, model, held) -> None:
        """Give each quantity the simulator holds (:class:`dynsim.core.symbols.Held`) its C form.

        A relay with hysteresis (Simulink's Relay block) is a mode m_k whose surface moves
        with it: g_k = z - (on + off)/2 + m_k (on - off)/2 is z - on while the output is
        low (m_k = -1) and z - off while it is high, so a crossing flips the mode and the
        new surface has the sign of the new side (on > off). Its output is
        low (1 - HI) + high HI, HI = 1 for m_k > 0: exactly low or high.

        An ideal diode's held conduction (:class:`dynsim.core.symbols.ConductionDefinition`) is
        the same kind of mode with g_k = (1 + m_k)/2 i + (1 - m_k)/2 (v - Vf): its current
        while conducting (m_k = 1), its voltage while blocking, so that a crossing flips
        it. Several diodes' surfaces hold each other's modes (a bridge), so every
        conduction mode is numbered before any of their surfaces is formed.
        """
        table = model.table
        conduction = {}
        for h in held:
            if h.held is not None and h.held.kind == "conduction":
                k = conduction[h] = len(self.surfaces)
                self.surfaces.append(sp.Integer(0))  # (formed below, every mode numbered)
                self.kinds[k], self.initial[k] = SurfaceKind.DIODE, int(h.held.initial)
                self.labels[k] = h.held.part or str(h)
                self.sub[table.backend_of(h)] = se.Symbol(f"HI({k})")
        for h, k in conduction.items():
            i, v = (sp.sympify(self.with_modes(self.c(table.to_backend(e, f"diode {h}"))))
                    for e in (h.held.current, h.held.voltage))
            m = sp.Symbol(f"m[{k}]")
            self.surfaces[k] = (1 + m) / 2 * i + (1 - m) / 2 * v
        for h in held:
            d = h.held
            if h in conduction:
                continue
            if d is None or d.kind not in ("relay", "contact", "play"):
                raise ModelError(
                    f"{h} is held by the simulator but has no definition this version "
                    "can compile; build it with ds.relay(...), ds.Stop or ds.Cable"
                )
            what = {"relay": f"relay {h}", "play": f"backlash {h}"}.get(d.kind) \
                or f"the contact {h} of {d.part}"

            def c(v, what=what):
                return sp.sympify(self.with_modes(self.c(table.to_backend(v, what))))

            if d.kind == "contact":
                self._contact(table.backend_of(h), d, c)
                continue
            if d.kind == "play":
                self._play(table.backend_of(h), d, c)
                continue
            z, on, off, high, low = (c(v) for v in (d.input, d.on, d.off, d.high, d.low))
            k = len(self.surfaces)
            m = sp.Symbol(f"m[{k}]")
            self.surfaces.append(z - (on + off) / 2 + m * (on - off) / 2)
            self.kinds[k] = SurfaceKind.HYST
            self.initial[k] = int(d.initial)
            self.labels[k] = str(h)
            hi = sp.Symbol(f"HI({k})")
            self.sub[table.backend_of(h)] = se.sympify(low * (1 - hi) + high * hi)

    def with_modes(self, e, register: bool = True):
        """Replace non-smooth functions by held modes, registering switching surfaces.

        With ``register=False`` (outputs) only the surfaces the dynamics registered become
        modes, so that an output reads the mode the run holds (a stuck contact's force is
        the force that holds it, not sign(0) = 0); a kink of the output alone stays the
        function itself and adds no event to the run.
        """
        if not _NONSMOOTH.search(str(e)):
            return e
        expr = sp.sympify(e)
        self._register = register
        try:
            out = self._rewrite(expr)
        finally:
            self._register = True
        return se.sympify(out)

    def _surface(self, surface) -> tuple[int, int] | None:
        """The index of switching surface ``surface`` (registered if new, unless outputs
        are being printed: then None) and the sign (+1 or -1) relating it to the
        registered one."""
        surface = sp.sympify(surface)
        for k, s in enumerate(self.surfaces):
            if k in self.kinds:  # a relay's or a contact's surface is its own
                continue
            if sp.simplify(s - surface) == 0:
                return k, 1
            if sp.simplify(s + surface) == 0:
                return k, -1
        # the same surface scaled by a constant (SymPy writes sign(w/N) as sign(w) but keeps
        # Eq(w/N, 0)): one mode, so that the flag Eq reads is the one the motion sets
        for k, s in enumerate(self.surfaces):
            sign = 0 if k in self.kinds else self._constant_sign(surface, s)
            if sign:
                return k, sign
        if not self._register:
            return None
        self.surfaces.append(surface)
        return len(self.surfaces) - 1, 1

    def _contact(self, backend, d, c) -> None:
        """A unilateral contact: two surfaces, its gap's rate v_k (kind SK_CONTACT: the
        state is held on v_k = 0 while it rests on the contact, the force being the
        weight of that sliding motion, see csrc/solvers.c) and the gap itself (SK_GAP:
        closing impacts, Newton's restitution law). The force is HI(v_k): 0 and 1 at the
        two corners, so the weight is the force itself."""
        rate, gap, e = c(d.rate), c(d.gap), c(d.restitution)
        kv = len(self.surfaces)
        self.surfaces.append(rate)
        self.kinds[kv], self.initial[kv] = SurfaceKind.CONTACT, -1
        kg = len(self.surfaces)
        self.surfaces.append(gap)
        self.kinds[kg], self.initial[kg] = SurfaceKind.GAP, 1
        self.links[kg] = kv
        self.restitution[kg] = e
        self.labels[kv] = self.labels[kg] = d.part
        self.sub[backend] = se.Symbol(f"HI({kv})")

    def _floor(self, z) -> sp.Symbol:
        """floor(z) as a held integer (SK_FLOOR, with the SK_AUX surface holding z): its
        event function (z - n)(n + 1 - z) is positive inside [n, n + 1)."""
        found = self._floors.get(z)
        if found is None:
            kf = self._linked(z, SurfaceKind.FLOOR, f"floor({self.show(z)})")
            found = self._floors[z] = sp.Symbol(f"MEM({kf})")
        return found

    def _linked(self, x, kind: int, label: str) -> int:
        """A surface of ``kind`` whose event function the simulator forms from the value of
        x, held on an auxiliary surface (SK_AUX, never an event) linked to it; its index."""
        kx = len(self.surfaces)
        self.surfaces.append(x)
        self.kinds[kx], self.initial[kx] = SurfaceKind.AUX, 0
        k = len(self.surfaces)
        self.surfaces.append(sp.Integer(1))
        self.kinds[k], self.initial[k] = kind, 0
        self.links[k] = kx
        self.labels[kx] = self.labels[k] = label
        return k

    def _play(self, backend, d, c) -> None:
        """The play operator: an auxiliary surface holding its input x (SK_AUX, never an
        event: its generated rate is x'), and the operator's own (SK_PLAY), whose event
        function the simulator forms from its mode: (w/2)^2 - (x - y_held)^2 while held
        (zero at both edges of the gap), m x' while engaged (zero where x turns). The output
        is x - w/2 engaged above (m = +1), x + w/2 below (m = -1), the held value at m = 0."""
        x, w, y0 = c(d.input), c(d.width), c(d.initial)
        kp = self._linked(x, SurfaceKind.PLAY, str(d.input))
        self.restitution[kp] = w
        self.memory0[kp] = y0
        hi, lo, mid = (sp.Symbol(f"{f}({kp})") for f in ("HI", "LO", "MID"))
        mem = sp.Symbol(f"MEM({kp})")
        self.sub[backend] = se.sympify(hi * (x - w / 2) + lo * (x + w / 2) + mid * mem)

    def _constant_sign(self, a, b) -> int:
        """+1 or -1 when a = c b with c a constant of known sign (numbers and the model's
        parameters, whose declared assumptions decide), else 0."""
        if a == 0 or b == 0 or not (a.free_symbols & b.free_symbols):
            return 0
        ratio = sp.simplify(a / b)
        names = {str(v) for v in self.sub.values() if str(v).startswith("p[")}
        if ratio.is_number:
            c = ratio
        elif {str(v) for v in ratio.free_symbols} <= names:
            users = {sp.Symbol(str(v)): self._user_parameter(str(v)) for v in ratio.free_symbols}
            if any(u is None for u in users.values()):
                return 0
            c = ratio.xreplace(users)
        else:
            return 0
        if c.is_positive:
            return 1
        if c.is_negative:
            return -1
        return 0

    def _user_parameter(self, c_name: str):
        for k, v in self.sub.items():
            if str(v) == c_name:
                return self.table.user_of(k)
        return None

    def _mode(self, surface) -> sp.Expr | None:
        found = self._surface(surface)
        if found is None:
            return None
        k, sign = found
        return sign * sp.Symbol(f"m[{k}]")

    def _relational(self, rel):
        if isinstance(rel, sp.And | sp.Or | sp.Not):
            return rel.func(*[self._relational(a) for a in rel.args])
        if rel in (sp.true, sp.false):
            return rel
        # sign is monotone, so a - b > 0 <=> m > 0 and a - b >= 0 <=> m >= 0: the relation is
        # kept as written, inclusivity included, and differs from its strict twin exactly
        # on the surface (m = 0), where the model's own value decides the start (set_modes)
        if isinstance(rel, sp.StrictGreaterThan | sp.GreaterThan | sp.StrictLessThan
                      | sp.LessThan):
            z = self._rewrite(rel.lhs - rel.rhs)
            m = self._mode(z)
            return rel.func(z, 0) if m is None else rel.func(m, 0)
        if isinstance(rel, sp.Eq | sp.Ne):
            # z = 0 holds exactly while the state is held on the surface z = 0 (Filippov
            # sliding, a stuck friction contact, or resting on it at mode 0): the flag
            # m[NG + k] that the simulator keeps (csrc/solvers.c), never a float comparison
            z = self._rewrite(rel.lhs - rel.rhs)
            found = self._surface(z)
            if found is None:  # an output's own condition, on no surface of the dynamics
                return rel.func(z, 0)
            on = sp.Symbol(f"m[NG+{found[0]}]")
            return sp.Ne(on, 0) if isinstance(rel, sp.Eq) else sp.Eq(on, 0)
        raise ModelError(
            f"the condition {rel} cannot switch a simulated model: write it with <, <=, >, >= "
            "or Eq(z, 0)"
        )

    def _rewrite(self, e):
        if e.is_Atom:
            return e
        if isinstance(e, sp.Piecewise):
            return sp.Piecewise(*[(self._rewrite(v), self._relational(c)) for v, c in e.args])
        if isinstance(e, sp.Max | sp.Min):
            return self._rewrite(_minmax_piecewise(e))
        if (isinstance(e, sp.Pow) and isinstance(e.base, sp.Abs)
                and not e.exp.is_integer):
            # |z|**p with p fractional (sqrt|v| of a turbulent orifice or a Stribeck law,
            # real_root): the held form (m z)**p is NaN once z has crossed zero and the step
            # that finds the crossing probes past it; |z| stays defined there. The surface
            # z = 0 is still located (it is the kink).
            z = self._rewrite(e.base.args[0])
            self._mode(z)
            return sp.Pow(sp.Abs(z), self._rewrite(e.exp))
        args = [self._rewrite(a) for a in e.args]
        if isinstance(e, sp.floor | sp.ceiling) and self._register:
            # a held integer: floor(z) = n while n <= z < n + 1 (ceiling(z) = -floor(-z)),
            # switched where z reaches an edge, so its jumps are located, not stepped over
            z = args[0] if isinstance(e, sp.floor) else -args[0]
            n = self._floor(z)
            return n if isinstance(e, sp.floor) else -n
        if isinstance(e, sp.sign | sp.Abs | sp.Heaviside):
            m = self._mode(args[0])
            if m is None:  # an output's own kink: the function itself
                return e.func(*args)
        if isinstance(e, sp.sign):
            return m
        if isinstance(e, sp.Abs):
            return m * args[0]
        if isinstance(e, sp.Heaviside):
            h0 = e.args[1] if len(e.args) > 1 else sp.S.Half
            # (1 + m)/2 is 0 or 1 off the surface; the second term is Heaviside(0) - 1/2 at m = 0
            return (1 + m) / 2 + (h0 - sp.S.Half) * (1 - m**2) if h0 != sp.S.Half \
                else (1 + m) / 2
        return e.func(*args) if args else e


def _is_heaviside(f) -> bool:
    """SymPy's Heaviside(z, h) with a number h: the prelude defines it in C (outputs and
    events keep it; in the dynamics it has become a mode already)."""
    if type(f).__name__ != "PyFunction" or f.get_name() != "Heaviside":
        return False
    s = sp.sympify(f)
    return isinstance(s, sp.Heaviside) and len(s.args) == 2 and s.args[1].is_Number


def _constant_value(f) -> float | None:
    """The value of a function of numbers alone (jn(0, 2)), or None if it is not real."""
    try:
        value = sp.sympify(f).evalf(30)
    except Exception:  # SymPy cannot evaluate it: the caller refuses the function
        return None
    if not (value.is_Number and value.is_real and value.is_finite):
        return None
    return float(value)


def _to_float(exact, n, what) -> float:
    """The correctly rounded double of an exact int or Fraction; beyond double range raises."""
    try:
        v = float(exact)
    except OverflowError:
        v = math.inf
    if math.isinf(v) or (v == 0.0 and exact != 0):
        raise ModelError(
            f"{what} contains the exact number {_short(exact)}, which is beyond the range "
            "of double precision (about 1e-308 to 1e308): rescale the model (choose other "
            "units) or make it a parameter"
        )
    return v


def _short(exact) -> str:
    """An exact number as written, or its order of magnitude when that is very long."""
    text = str(exact)
    if len(text) <= 60:
        return text
    q = Fraction(exact)
    mag = math.log10(abs(q.numerator)) - math.log10(q.denominator)
    sign = "-" if q < 0 else ""
    return f"of about {sign}1e{math.floor(mag)} (written with {len(text)} digits)"


_THIRD = se.Symbol(repr(1.0 / 3.0))  # a literal: pow(z, 0.3333333333333333), not cbrt(z)


#: equations longer than this (characters of C) are compiled in a unit of their own, in
#: parallel with the solvers and at -O1: gcc's time grows faster than linearly in a
#: function's size, and a small model keeps them inlined into the integrators
SPLIT_EQUATIONS = 60_000

#: C's NAN (math.h): the value of a law where a model deliberately has none
_NO_LAW = se.Symbol("NAN")


def _literal(value: float, shown: str, what: str):
    """A symbol printed as the C double literal of ``value`` (repr: round-trips exactly)."""
    if not math.isfinite(value):
        raise ModelError(
            f"{what} contains the number {shown}, which is not a finite double: rescale the "
            "model or make it a parameter"
        )
    if value < 0:
        return -se.Symbol(repr(-value))
    return se.Symbol(repr(value))


def _ccode(e, what: str) -> str:
    try:
        return se.ccode(e)
    except Exception as exc:  # SymEngine raises a bare RuntimeError('Not supported')
        if "(Expr, True)" in str(exc):
            raise ModelError(
                f"{what} contains a Piecewise without an 'otherwise' branch, so it has no "
                f"value outside its conditions: add a last branch (value, True): {e}"
            ) from exc
        raise ModelError(f"{what} cannot be written in C ({exc}): {e}") from exc


def _block(name_values, indent="    ", what: str = "the model") -> str:
    """C statements assigning each (target, expression) with shared subexpressions."""
    if not name_values:
        return ""
    targets = [n for n, _ in name_values]
    exprs = [v for _, v in name_values]
    reps, reduced = se.cse(exprs)
    lines = [f"{indent}const double {_ccode(s, what)} = {_ccode(v, what)};" for s, v in reps]
    lines += [f"{indent}{tgt} = {_ccode(v, what)};" for tgt, v in zip(targets, reduced)]
    return "\n".join(lines)


def _constant(e, known: dict) -> bool:
    """Whether e holds only parameters (C names p[k]) and numbers: fixed during a run."""
    c = known.get(e)
    if c is None:
        c = known[e] = all(str(s).startswith("p[") for s in e.free_symbols)
    return c


def grouped(e, known: dict | None = None):
    """A sum with its terms grouped by the factors that vary during a run.

    sum_k (c_k * f) = f * sum_k c_k, with f the product of a term's factors that hold a
    state, an input, t or a mode and c_k the rest (numbers and parameters), and the common
    factors of the c_k taken out of their sum: the mass matrix of the n-link pendulum,
    M_ij = sum_{k >= max(i, j)} m_k l_i l_j cos(q_i - q_j) expanded, becomes cos(q_i) cos(q_j)
    l_i l_j (m_j + ... + m_{n-1}) + ..., whose parameter sums recur across entries (and
    so become one common subexpression each). An exact rewrite (distributivity); only the
    rounding of the sum changes. Sums of fewer than 3 terms are left as they are.
    """
    if type(e).__name__ != "Add" or len(e.args) < 3:
        return e
    known = {} if known is None else known  # factor -> constant? (factors recur)
    groups: dict = {}
    order = []
    for term in e.args:
        factors = term.args if type(term).__name__ == "Mul" else (term,)
        flags = [_constant(f, known) for f in factors]
        vary = tuple(sorted((f for f, c in zip(factors, flags, strict=True) if not c),
                            key=str))
        const = [f for f, c in zip(factors, flags, strict=True) if c]
        if vary not in groups:
            groups[vary] = []
            order.append(vary)
        groups[vary].append(const)
    if len(order) == len(e.args):
        return e  # no two terms share their varying part
    out = []
    for vary in order:
        consts = groups[vary]
        common = set(consts[0])
        for c in consts[1:]:
            common &= set(c)
        common.discard(se.Integer(-1))
        rest = se.Add(*[se.Mul(*[f for f in c if f not in common]) for c in consts])
        out.append(se.Mul(*common, rest, *vary))
    return se.Add(*out)


#: A block of statements larger than this many expression nodes is split into functions
#: of about this size, each with the common subexpressions of its own statements (SymEngine's
#: cse and gcc's register allocation both grow faster than linearly with a block's size:
#: one 500 kB function of the 30-link pendulum took gcc -O1 59 s, 23 s of it in register
#: assignment). Smaller blocks are one function with one cse, as before.
SPLIT_NODES = 1000


def _nodes(e, seen: set) -> int:
    """The expression nodes of e not counted before (a DAG's size)."""
    if e in seen:
        return 0
    seen.add(e)
    return 1 + sum(_nodes(a, seen) for a in e.args)


def _chunks(name_values, limit: int) -> list[list]:
    """Consecutive (target, expression) groups of about ``limit`` nodes each."""
    out, cur, size, seen = [], [], 0, set()
    for tv in name_values:
        k = _nodes(tv[1], seen)
        if cur and size + k > limit:
            out.append(cur)
            cur, size, seen = [], 0, set()
            k = _nodes(tv[1], seen)
        cur.append(tv)
        size += k
    if cur:
        out.append(cur)
    return out


def _split_block(fname: str, decl: str, args: str, name_values,
                 what: str) -> tuple[str, str]:
    """(helper functions, body) computing the statements of ``name_values`` inside the
    function ``fname``(``decl``): one block when small, else parts of about SPLIT_NODES
    nodes, each a static function with its own common subexpressions (the parts write
    disjoint targets, in order)."""
    parts = _chunks(name_values, SPLIT_NODES) if name_values else []
    if len(parts) <= 1:
        return "", _block(name_values, what=what)
    helpers, calls = [], []
    void = " ".join(f"(void){a.strip()};" for a in args.split(","))
    for k, part in enumerate(parts):
        helpers += [f"static void {fname}_part{k}({decl}) {{", f"    {void}",
                    _block(part, what=what), "}"]
        calls.append(f"    {fname}_part{k}({args});")
    return "\n".join(helpers), "\n".join(calls)


_DEPTH = 4000  # Python frames for converting deeply nested expressions (~4 per level)


def generate(model, events=(), signals=None, jacobian: bool = True) -> ModelCode:
    """C source for ``model`` (a StateSpace) with user ``events`` and input ``signals``.

    ``signals`` maps each input index to a Signal; numbers go into the run-time array sp.
    ``jacobian=False`` leaves the analytic Jacobian out (the explicit methods never use
    it, and it is the largest part of a big model's code): ``jacobian_source`` is then
    empty and the library's Jacobian, should anything ask for it, is forward differences
    of the right-hand side.
    """
    # SymPy <-> SymEngine conversion recurses once per nesting level: sin(sin(...(x)))
    # 300 deep needs more than Python's default 1000 frames. A bounded raise, so that the C
    # stack of a thread cannot overflow; deeper still is a clear error, not a RecursionError.
    model = contract_of(model)
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, _DEPTH))
    try:
        return _generate(model, events, signals, jacobian)
    except RecursionError:
        raise ModelError(
            "the model's expressions are nested too deeply to be compiled (more than about "
            f"{_DEPTH // 4} levels of functions inside functions): introduce intermediate "
            "states or simplify the model"
        ) from None
    finally:
        sys.setrecursionlimit(old)


def _generate(model, events, signals, jacobian: bool = True) -> ModelCode:
    table = model.table
    ev_exprs = [table.to_backend(ev.expression, f"event {ev.label}") for ev in events]
    resets = [
        [(model.state_index(k, f"the reset of event {ev.label}"),
          table.to_backend(v, f"the reset of event {ev.label}"))
         for k, v in (ev.reset or {}).items()]
        for ev in events
    ]
    held = [p for p in model.parameters if isinstance(p, Held)]
    # a relay's thresholds, a stop's restitution: through the table like the equations
    held_exprs = [table.to_backend(v, f"the definition of {h}") for h in held
                  if h.held is not None for v in vars(h.held).values()
                  if isinstance(v, sp.Basic)]
    samples = list(model.samples)
    parameters = _parameters(model, ev_exprs + [v for r in resets for _, v in r] + held_exprs
                             + [v for _, v in samples])
    pr = _Printer(model, parameters)
    pr.held(model, held)
    nx, nu = len(model.x), len(model.u)
    names = model.state_names
    # the mass matrix holds its non-smooth functions as modes too, on the same surfaces as
    # phi: (2 + sign q) q'' = -q must switch at q = 0 exactly, not be integrated across it
    known: dict = {}  # factor -> whether it is constant during a run (see grouped)
    # E[i]: column -> entry, its nonzero entries only; held[i]: their columns (its structure)
    E, held = [], []
    for i, row in enumerate(model.E):
        E.append({})
        held.append([])
        for j, e in row.items():
            e = se.sympify(e)
            held[i].append(j)
            if isinstance(e, se.Number):  # most entries (1, a mass): nothing to print
                E[i][j] = e
                continue
            e = pr.c(e)
            pr.check_piecewise(e.atoms(se.Piecewise),
                               f"the mass matrix entry E[{names[i]}, {names[j]}]")
            E[i][j] = grouped(compact(pr.with_modes(e)), known)
    phi = []
    for i, p in enumerate(model.phi):
        what = f"the equation of {names[i]}'"
        p = pr.c(p)
        pr.check_piecewise(p.atoms(se.Piecewise), what)  # shown before modes replace it
        phi.append(pr.ready(grouped(compact(pr.with_modes(p)), known), what))
    # unit rows: E row i = e_i and column i zero elsewhere; the rest form the block E_BB
    in_column = [0] * nx
    for cols in held:
        for j in cols:
            in_column[j] += 1
    unit = [i for i in range(nx) if held[i] == [i] and E[i][i] == 1 and in_column[i] == 1]
    is_unit = set(unit)
    B = [i for i in range(nx) if i not in is_unit]
    for i in B:
        for j in held[i]:  # (a unit row's column is zero in the block's rows)
            E[i][j] = pr.ready(E[i][j], f"the mass matrix entry E[{names[i]}, {names[j]}]")
    pr.check_symbols(phi + [E[i][j] for i in B for j in held[i]], "the model")
    diagonal = bool(B) and all(held[i] in ([i], []) for i in B)
    position = {j: b for b, j in enumerate(B)}
    blocks = [] if diagonal or len(B) <= 2 else _triangular_blocks(
        [[position[j] for j in held[i] if j in position] for i in B])
    X = [se.Symbol(f"x[{i}]") for i in range(nx)]
    F = [se.Symbol(f"f[{i}]") for i in range(nx)]
    # d/dx_k of phi_i - E_iB f_B, only where x_k appears (the sparsity of the model: a
    # chain's rows hold a few states each, so this is O(nonzeros), not O(nx^2 NB))
    index = {X[k]: k for k in range(nx)}

    def states_in(e) -> set[int]:
        return set() if isinstance(e, se.Number) else {
            index[v] for v in e.free_symbols if v in index}

    in_E = {i: [(j, states_in(E[i][j])) for j in held[i]] for i in B}
    R, pattern = [], []
    for i in range(nx) if jacobian else ():
        ks = states_in(phi[i]) | {k for _, ks in in_E.get(i, []) for k in ks}
        for k in sorted(ks):
            r = diff(phi[i], X[k])
            for j, kj in in_E.get(i, []):
                if k in kj:
                    r -= diff(E[i][j], X[k]) * F[j]
            if r == 0:
                continue
            pattern.append((i, k))
            R.append((f"J[{i * nx + k}]", pr.ready(
                grouped(compact(r), known),
                f"the Jacobian entry d({names[i]}')/d({names[k]}), which Radau uses,")))
    # outputs read the modes of the dynamics' surfaces (after the Jacobian: no new surface)
    outputs = [pr.ready(grouped(compact(pr.with_modes(pr.c(g), register=False)), known),
                        f"output {name}")
               for name, g in model.outputs.items()]
    output_rates = _output_rates(pr, model, known, X, F, nu)
    user_events = [pr.ready(pr.c(e), f"event {ev.label}") for e, ev in zip(ev_exprs, events)]
    pr.check_symbols(outputs, "an output")
    pr.check_symbols(user_events, "an event")
    ng, nev, ny = len(pr.surfaces), len(user_events), len(outputs)
    surfaces = [pr.ready(se.sympify(s), "a switching surface of a non-smooth function")
                for s in pr.surfaces]
    pr.check_symbols(surfaces, "a switching surface of a non-smooth function")
    # dg/dt along the flow, d g_k/dx f + dg_k/dt + dg_k/du u': the simulator decides from
    # these rates which side's law carries the state off a surface, and holds the state on
    # it (Filippov sliding) when both push it back (csrc/solvers.c, slide_solve)
    T, U = se.Symbol("t"), [se.Symbol(f"u[{j}]") for j in range(nu)]
    DU = [se.Symbol(f"du[{j}]") for j in range(nu)]
    rates, surf_u, watched = [], False, set()
    for k, g in enumerate(surfaces):
        r = diff(g, T)
        for i in range(nx):
            r += diff(g, X[i]) * F[i]
        for j in range(nu):
            dg = diff(g, U[j])
            if dg != 0:
                surf_u = True
                watched.add(j)
                r += dg * DU[j]
        rates.append((f"r[{k}]", pr.ready(compact(r), "the rate of a switching surface")))
    nested = {k for k, g in enumerate(surfaces) if pr.kinds.get(k, SurfaceKind.PLAIN) == 0
              and any(str(v).startswith("m[") for v in g.free_symbols)}
    src = [
        "/* generated by dynsim: one model, its events and input signals */",
        _PRELUDE,
        f"#define NX {nx}\n#define NU {nu}\n#define NP {len(parameters)}\n#define NY {ny}",
        f"#define NG {ng}\n#define NEV {nev}\n#define NB {len(B)}",
        # a diagonal mass block (masses on their own coordinates: a chain) is held as its
        # diagonal and solved by division, O(NB) rather than a dense LU's O(NB^3)
        f"#define EB_DIAGONAL {int(diagonal)}",
        # a block lower triangular E_BB (a model with its sensitivities, an interconnection)
        # is factored by its diagonal blocks
        f"#define EB_NBLK {len(blocks) - 1 if len(blocks) > 2 else 1}",
        "__attribute__((unused))",
        f"static const int EBLK[{max(len(blocks), 1)}] = "
        f"{{{', '.join(map(str, blocks)) or '0'}}};",
        f"#define HAVE_JACOBIAN {int(jacobian)}  /* 0: forward differences (explicit methods)*/",
        _band_code(newton_band(nx, pattern, B, held, diagonal, _velocity_rows(phi, unit))
                   if jacobian else None),
        "#define MEM(k) (m[2 * NG + (k)])  /* a play operator's held output */",
        # unused when there is no mass-matrix block (NB = 0) or no event: not a warning
        "__attribute__((unused))",
        f"static const int BIDX[{max(len(B), 1)}] = {{{', '.join(map(str, B)) or '0'}}};",
        _read("csrc/tableaux.h"),
        "@EQUATIONS@",
        _JRHS_SIGNATURE + ";  /* in the Jacobian's own translation unit */" if jacobian else "",
        "__attribute__((unused))",
        "static void model_events(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *g) {",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)g;",
        _block([(f"g[{k}]", s) for k, s in enumerate(surfaces)]
               + [(f"g[{ng + k}]", e) for k, e in enumerate(user_events)],
               what="the events and switching surfaces"),
        "}",
        "__attribute__((unused))",  # events that also fire at the start (Event.at_start)
        f"static const int EV_START[{max(nev, 1)}] = "
        f"{{{', '.join(str(int(ev.at_start)) for ev in events) or '0'}}};",
        f"#define SURF_U {int(surf_u)}  /* the surfaces depend on the inputs */",
        "__attribute__((unused))",
        f"static const int SKIND[{max(ng, 1)}] = "
        f"{{{', '.join(str(int(pr.kinds.get(k, 0))) for k in range(max(ng, 1)))}}};",
        f"#define NW {MODE_WORD}  /* numbers per surface in a mode word */",
        "__attribute__((unused))",
        # a surface with modes inside it (the sign of a saturation): its own mode follows
        f"static const int SNEST[{max(ng, 1)}] = "
        f"{{{', '.join(str(int(k in nested)) for k in range(max(ng, 1)))}}};",
        f"#define ANY_NESTED {int(bool(nested))}",
        "__attribute__((unused))",
        f"static const int SLINK[{max(ng, 1)}] = "
        f"{{{', '.join(str(pr.links.get(k, -1)) for k in range(max(ng, 1)))}}};",
        _restitution_code(pr, ng),
        _axis_code(pr, surfaces, X),
        "__attribute__((unused))",
        f"static const double MINIT[{max(ng, 1)}] = "
        f"{{{', '.join(str(float(pr.initial.get(k, 0))) for k in range(max(ng, 1)))}}};",
        "__attribute__((unused))",
        "static void model_srate(double t, const double *x, const double *u, const double *du,"
        " const double *p, const double *m, const double *f, double *r) {",
        "    (void)t; (void)x; (void)u; (void)du; (void)p; (void)m; (void)f; (void)r;",
        _block(rates, what="the rates of the switching surfaces"),
        "}",
        _reset_code(pr, events, resets),
        _sample_code(pr, samples, model.sample_time),
        _inputs_code(signals or {}, nu),
    ]
    phi_helpers, phi_body = _split_block(
        "model_phi", "double t, const double *x, const double *u, const double *p, "
        "const double *m, double *phi, double *Eb", "t, x, u, p, m, phi, Eb",
        [(f"phi[{i}]", phi[i]) for i in range(nx)]
        + ([(f"Eb[{a}]", E[i].get(i, se.Integer(0))) for a, i in enumerate(B)]
           if diagonal else
           [(f"Eb[{a * len(B) + position[j]}]", E[i][j]) for a, i in enumerate(B)
            for j in held[i]]), "the model's equations")
    out_helpers, out_body = _split_block(
        "model_outputs", "double t, const double *x, const double *u, const double *p, "
        "const double *m, double *y", "t, x, u, p, m, y",
        [(f"y[{k}]", g) for k, g in enumerate(outputs)], "the outputs")
    rate_helpers, rate_body = _split_block(
        "model_orate", "double t, const double *x, const double *u, const double *du, "
        "const double *p, const double *m, const double *f, double *yr",
        "t, x, u, du, p, m, f, yr", [(f"yr[{k}]", r) for k, r in enumerate(output_rates)],
        "the rates of the outputs")
    equations = "\n".join([
        phi_helpers,
        "{linkage}void model_phi(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *phi, double *Eb){end}",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)Eb;",
        f"    for (int z = 0; z < {len(B) * len(B)}; z++) Eb[z] = 0.0;"
        if B and not diagonal else "",
        phi_body,
        "}",
        out_helpers,
        "{linkage}void model_outputs(double t, const double *x, const double *u, "
        "const double *p, const double *m, double *y){end}",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)y;",
        out_body,
        "}",
        rate_helpers,
        "{linkage}void model_orate(double t, const double *x, const double *u, "
        "const double *du, const double *p, const double *m, const double *f, "
        "double *yr){end}",
        "    (void)t; (void)x; (void)u; (void)du; (void)p; (void)m; (void)f; (void)yr;",
        rate_body,
        "}"])
    own_unit = len(equations) > SPLIT_EQUATIONS
    hidden = '__attribute__((visibility("hidden"))) '
    if own_unit:  # prototypes here, the definitions in their unit
        protos = [line.format(linkage=hidden, end=";") for line in equations.split("\n")
                  if line.startswith("{linkage}")]
        src[src.index("@EQUATIONS@")] = "\n".join(protos)
        equations_source = "\n".join([
            _PRELUDE, f"#define NG {ng}",
            "#define MEM(k) (m[2 * NG + (k)])  /* a held value (play, floor) */",
            equations.replace("{linkage}", hidden).replace("{end}", " {")])
    else:
        src[src.index("@EQUATIONS@")] = (equations.replace("{linkage}", "static ")
                                         .replace("{end}", " {"))
        equations_source = ""
    text = "\n".join(src) + "\n" + c_header() + _read("csrc/solvers.c") + _ABI
    # The Jacobian is only needed by Radau, seldom evaluated, and the largest function by
    # far: in a unit of its own it compiles in parallel, and with less optimization when big.
    jac_helpers, jac_body = _split_block(
        "model_jrhs", "double t, const double *x, const double *u, const double *p, "
        "const double *m, const double *f, double *J", "t, x, u, p, m, f, J", R,
        "the Jacobian")
    jac = "\n".join([_PRELUDE, f"#define NG {ng}",
                     "#define MEM(k) (m[2 * NG + (k)])  /* a held value (play, floor) */",
                     jac_helpers, _JRHS_SIGNATURE + " {",
                     "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)f;",
                     f"    for (int z = 0; z < {nx * nx}; z++) J[z] = 0.0;",
                     jac_body, "}"]) if jacobian else ""
    return ModelCode(text, jac, nx, nu, len(parameters), ny, ng, nev, parameters,
                     surfaces=[pr.show(s) for s in surfaces],
                     kinds=[SurfaceKind(pr.kinds.get(k, 0)) for k in range(ng)],
                     labels=[pr.labels.get(k, "") for k in range(ng)],
                     equations_source=equations_source,
                     watched_inputs=sorted(watched | {
                         j for e in user_events for j in range(nu)
                         if U[j] in se.sympify(e).free_symbols}))


def _output_rates(pr: _Printer, model, known: dict, X, F, nu: int) -> list:
    """dy_k/dt along the flow, dh_k/dx f + dh_k/dt + dh_k/du u' for each output y_k = h_k
    (with the modes the run holds, constant between switches): an extremum of an output is
    a root of its rate, which the run's states give as exactly as its values (the
    derivative of the value's interpolant is an order less exact; numeric/dense.py). An
    output whose rate C cannot evaluate (a kink of the output alone, a function SymPy
    cannot differentiate) gets NaN, and its extrema fall back to its interpolant's."""
    T, U = se.Symbol("t"), [se.Symbol(f"u[{j}]") for j in range(nu)]
    DU = [se.Symbol(f"du[{j}]") for j in range(nu)]
    out = []
    for name, g in model.outputs.items():
        try:
            h = pr.with_modes(pr.c(g), register=False)
            r = diff(h, T)
            for i, x in enumerate(X):
                r += diff(h, x) * F[i]
            for j, u in enumerate(U):
                r += diff(h, u) * DU[j]
            out.append(pr.ready(grouped(compact(r), known), f"the rate of output {name}"))
        except (ModelError, RuntimeError, TypeError, ValueError, NotImplementedError):
            out.append(_NO_RATE)
    return out


_NO_RATE = se.Symbol("NAN")  # (math.h's quiet NaN)


#: From this many states on, an explicit method's library is built without the analytic
#: Jacobian (simulate._prepared); below, one library with it serves every method.
LAZY_JACOBIAN_STATES = 32

#: Radau's Newton matrices mu/h I - J are factored as band matrices (after a reverse
#: Cuthill-McKee ordering) from this many states on, when the band is narrow enough; below
#: it, and for wide bands, dense LU (small models keep their digits).
BAND_MIN_STATES = 32

#: A Newton matrix with no narrow band is factored as a sparse matrix (minimum-degree
#: order, diagonal pivots) when that costs at most this fraction of a dense LU's flops.
SPARSE_LU_FRACTION = 0.125


@dataclass(frozen=True)
class Band:
    """The Newton matrix's band: ``order[new] = old`` state index (over the states the
    factored matrix keeps), ``kl``/``ku`` its lower and upper bandwidths in that order;
    ``positions``/``velocities``: the rows x_p' = x_v folded out (see `newton_band`), and
    ``coupling`` the (q, p) entries of J from a kept row q to a position p. ``None`` from
    `newton_band` means dense LU of the whole matrix."""

    order: tuple[int, ...]
    kl: int
    ku: int
    positions: tuple[int, ...] = ()
    velocities: tuple[int, ...] = ()
    coupling: tuple[tuple[int, int], ...] = ()
    # no narrow band: the LU factors' filled pattern in ``order`` (see `_sparse_of`)
    lu: SparseLU | None = None


@dataclass(frozen=True)
class SparseLU:
    """The filled pattern of a sparse LU, rows in the elimination order: row i holds L's
    columns (< i), the diagonal at ``diag[i]``, then U's columns (> i), ascending, from
    ``rowptr[i]`` to ``rowptr[i + 1]``; ``flops`` estimates one factorization's cost."""

    rowptr: tuple[int, ...]
    cols: tuple[int, ...]
    diag: tuple[int, ...]
    flops: int


def _triangular_blocks(rows: list[list[int]]) -> list[int]:
    """The finest contiguous block lower triangular partition of a square pattern (row r
    holds the columns rows[r]): the boundaries 0 = b_0 < b_1 < ... < b_K = n such that no
    row above a boundary has an entry at or right of it. [0, n] when there is none."""
    n = len(rows)
    out, reach = [0], -1
    for r in range(n):
        reach = max([reach, r, *rows[r]])
        if reach == r and r + 1 < n:
            out.append(r + 1)
    return out + [n]


def _velocity_rows(phi, unit: list[int]) -> dict[int, int]:
    """Unit rows x_p' = x_v (a position whose rate is a velocity state), p -> v, with no v
    itself such a position and no two positions sharing a velocity."""
    found = {}
    for i in unit:
        m = re.fullmatch(r"x\[(\d+)\]", str(phi[i]))
        if m and int(m.group(1)) != i:
            found[i] = int(m.group(1))
    seen, out = set(), {}
    for p, v in found.items():
        if v not in found and v not in seen:
            seen.add(v)
            out[p] = v
    return out


def newton_band(nx: int, pattern, block: list[int], held, diagonal: bool,
                velocity_of: dict[int, int] | None = None) -> Band | None:
    """The band of J = E^-1 (dphi/dx - dE/dx f) in a bandwidth-reducing order.

    Rows x_p' = x_v (``velocity_of``: a mechanical model's positions) are folded out of the
    Newton system (gamma I - J) z = r, as RADAU5 does for second-order systems (Hairer and
    Wanner, Solving ODEs II, IV.8, its M1 option): gamma z_p - z_v = r_p gives z_p =
    (r_p + z_v) / gamma, and the other rows Q solve
    K z_Q = r_Q + J_QP r_P / gamma,  K = gamma I - J_QQ - J_QP Pi / gamma,
    with Pi taking z_v for z_p: half the size, and for a chain of masses a tridiagonal K.
    The fold is used when it leaves a narrow band.

    ``pattern``: the (row, state) entries of dphi/dx - dE/dx f the code writes. A diagonal
    mass block keeps that pattern; any other block E_BB couples the rows of each connected
    group of its entries (E_BB^-1 of an irreducible block is full), so every row of a group
    takes the union of the group's patterns. The order is SciPy's reverse Cuthill-McKee of
    the symmetrized pattern (George and Liu, Computer Solution of Large Sparse Positive
    Definite Systems, 1981, ch. 4); partial pivoting then needs kl extra upper diagonals
    (LAPACK's dgbtrf storage). The band is used when it is narrow: 2 (2 kl + ku + 1) <= nx,
    where its factorization costs about nx kl (2 kl + ku) flops, at most 3/8 of a dense LU's.
    """
    if nx < BAND_MIN_STATES:
        return None
    velocity_of = velocity_of or {}
    rows: list[set[int]] = [set() for _ in range(nx)]
    for i, k in pattern:
        rows[i].add(k)
    if block and not diagonal:
        parent = {i: i for i in block}

        def find(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i in block:
            for j in held[i]:
                if j in parent:
                    parent[find(i)] = find(j)
        groups: dict[int, set[int]] = {}
        for i in block:
            groups.setdefault(find(i), set()).update(rows[i])
        for i in block:
            rows[i] = set(groups[find(i)])
    if velocity_of and all(rows[p] <= {v} for p, v in velocity_of.items()):
        kept = [i for i in range(nx) if i not in velocity_of]
        band = _structure_of(kept, {q: {velocity_of.get(k, k) for k in rows[q]}
                                    for q in kept})
        if band is not None:
            coupling = tuple((q, k) for q in kept for k in sorted(rows[q])
                             if k in velocity_of)
            return Band(band.order, band.kl, band.ku, tuple(velocity_of),
                        tuple(velocity_of.values()), coupling, band.lu)
    return _structure_of(list(range(nx)), {i: rows[i] for i in range(nx)})


def _structure_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """A narrow band (partial pivoting), else a sparse LU that costs at most
    SPARSE_LU_FRACTION of a dense one, else None (dense LU)."""
    return _band_of(states, rows) or _sparse_of(states, rows)


def _sparse_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """The minimum-degree order of the symmetrized pattern and the filled pattern of its
    LU factors with diagonal pivots (George and Liu, "The evolution of the minimum degree
    ordering algorithm", SIAM Review 31, 1989): eliminating a state joins its remaining
    neighbours, so its neighbours at that moment are its row of U (and column of L). None
    when the factorization would cost more than SPARSE_LU_FRACTION of a dense LU's
    2 n^3 / 3 flops; the count stops there, so a dense pattern costs little to refuse."""
    n = len(states)
    at = {s: k for k, s in enumerate(states)}
    adj: list[set[int]] = [set() for _ in range(n)]
    for i in states:
        a = at[i]
        for k in rows[i]:
            b = at[k]
            if a != b:
                adj[a].add(b)
                adj[b].add(a)
    budget = SPARSE_LU_FRACTION * 2 * n**3 / 3
    heap = [(len(s), v) for v, s in enumerate(adj)]
    heapq.heapify(heap)
    done = [False] * n
    order: list[int] = []
    upper: list[set[int]] = [set() for _ in range(n)]
    flops = 0
    while heap:
        d, v = heapq.heappop(heap)
        if done[v] or d != len(adj[v]):
            continue  # eliminated, or its degree changed since this entry
        done[v] = True
        order.append(v)
        nb = upper[v] = adj[v]
        adj[v] = set()
        flops += 2 * len(nb) * len(nb) + len(nb)
        if flops > budget:
            return None
        for a in nb:
            s = adj[a]
            s.discard(v)
            s |= nb
            s.discard(a)
            heapq.heappush(heap, (len(s), a))
    pos = {v: k for k, v in enumerate(order)}
    lower: list[list[int]] = [[] for _ in range(n)]
    for v in order:
        for u in upper[v]:
            lower[pos[u]].append(pos[v])
    rowptr, cols, diag = [0], [], []
    for r, v in enumerate(order):
        cols += sorted(lower[r])
        diag.append(len(cols))
        cols.append(r)
        cols += sorted(pos[u] for u in upper[v])
        rowptr.append(len(cols))
    return Band(tuple(states[v] for v in order), 0, 0,
                lu=SparseLU(tuple(rowptr), tuple(cols), tuple(diag), flops))


def _band_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """The reverse Cuthill-McKee order of ``states`` under the pattern ``rows`` (state ->
    the states its row holds, all among ``states``) and its bandwidths, or None when wide."""
    n = len(states)
    at = {s: k for k, s in enumerate(states)}
    r = [at[i] for i in states for _ in rows[i]] + list(range(n))
    c = [at[k] for i in states for k in rows[i]] + list(range(n))
    P = sps.csr_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
    order = reverse_cuthill_mckee((P + P.T).tocsr(), symmetric_mode=True)
    new = np.empty(n, dtype=int)
    new[order] = np.arange(n)
    d = new[np.asarray(r)] - new[np.asarray(c)]  # row - column in the new order
    kl, ku = int(max(d.max(), 0)), int(max(-d.min(), 0))
    if 2 * (2 * kl + ku + 1) > n:  # wide: dense LU costs about as little (n^3 / 3 flops)
        return None
    return Band(tuple(states[int(o)] for o in order), kl, ku)


def _band_code(band: Band | None) -> str:
    def arr(name, values):
        values = list(values) or [0]
        return (f"__attribute__((unused)) static const int {name}[{len(values)}] = "
                f"{{{', '.join(map(str, values))}}};")

    if band is None:
        return ("#define JBAND 0\n#define JSPARSE 0\n#define JKL 0\n#define JKU 0\n"
                "#define JRED 0\n" + arr("JPERM", []))
    vel_of = dict(zip(band.velocities, band.positions, strict=True))
    new = {s: k for k, s in enumerate(band.order)}
    lu = band.lu
    sparse = [] if lu is None else [
        f"#define SNNZ {len(lu.cols)}  /* about {lu.flops} flops a factorization */",
        arr("SRP", lu.rowptr), arr("SCI", lu.cols), arr("SDIAG", lu.diag)]
    return "\n".join([
        "#define JBAND 1  /* Radau's Newton matrices by their structure */",
        f"#define JSPARSE {int(lu is not None)}  /* 1: a sparse LU, 0: a band */",
        *sparse,
        f"#define JKL {band.kl}\n#define JKU {band.ku}",
        f"#define JRED {len(band.positions)}  /* rows x_p' = x_v folded out */",
        f"#define NJQP {len(band.coupling)}",
        arr("JPERM", band.order),
        arr("RPOS", band.positions), arr("RVEL", band.velocities),
        # per kept state (band order): the position whose velocity it is, or -1
        arr("RPOS_OF", [vel_of.get(s, -1) for s in band.order]),
        arr("JQP_R", [new[q] for q, _ in band.coupling]),
        arr("JQP_S", [q for q, _ in band.coupling]), arr("JQP_C", [p for _, p in band.coupling]),
    ])


# After solvers.c, so that sizeof(Run) is the one the integrators use. build.load compares
# these with what Python expects before running anything: a library of another model, or
# one built against another Run layout, is rebuilt instead of executed. DYNSIM_KEY is the
# cache key, given to the compiler with -D (the source cannot contain its own hash).
# dynsim_abi writes at most 64 longs (build.py's buffer), out[0] always the version.
ABI_VERSION = 7
_ABI = f"""
#ifndef DYNSIM_KEY
#define DYNSIM_KEY ""
#endif
const char *dynsim_key(void) {{ return DYNSIM_KEY; }}
void dynsim_abi(long *out) {{
    out[0] = {ABI_VERSION}; out[1] = NX; out[2] = NU; out[3] = NP; out[4] = NY; out[5] = NG;
    out[6] = NEV; out[7] = (long) sizeof(Run);
}}
"""


def _parameters(model, extra_exprs) -> list:
    """The model's parameters and those that only events or resets use, sorted by name."""
    found = {p.name: p for p in model.parameters if not isinstance(p, Held)}
    states = {str(x) for x in model.x} | {str(u) for u in model.u}
    for e in extra_exprs:
        for s in e.free_symbols:
            user = model.table.user_of(s)
            if (isinstance(user, sp.Symbol) and str(s) not in states and user != t
                    and not isinstance(user, Input | Multiplier | Held)):
                found.setdefault(user.name, user)
    return [found[k] for k in sorted(found)]


def _read(name: str) -> str:
    return resources.files("dynsim.numeric").joinpath(name).read_text()


def _axis_code(pr: _Printer, surfaces, X) -> str:
    """C for the plain surfaces and contact gaps that are one state times a constant plus a
    constant (v - v_belt, h - lower): the state's index and the constant, with which the
    simulator puts the state exactly on such a surface (a stuck contact, an impact) and
    holds it there (csrc/solvers.c, slide_solve)."""
    lines = ["__attribute__((unused))",
             "static int model_saxis(int k, const double *p, double *coef) {",
             "    (void)k; (void)p; (void)coef;"]
    names = {str(x): i for i, x in enumerate(X)}

    def constant(v) -> bool:  # a parameter or a literal number
        return str(v).startswith("p[") or bool(_LITERAL.match(str(v)))

    for k, g in enumerate(surfaces):
        if pr.kinds.get(k, 0) not in (SurfaceKind.PLAIN, SurfaceKind.GAP):
            continue
        states = [names[str(v)] for v in g.free_symbols if str(v) in names]
        if len(states) != 1 or any(str(v) not in names and not constant(v)
                                   for v in g.free_symbols):
            continue
        i = states[0]
        d = diff(g, X[i])
        if d == 0 or not all(constant(v) for v in d.free_symbols):
            continue
        lines.append(f"    if (k == {k}) {{ *coef = {_ccode(d, 'a switching surface')}; "
                     f"return {i}; }}")
    lines.append("    return -1;\n}")
    return "\n".join(lines)


def _restitution_code(pr: _Printer, ng: int) -> str:
    """C for each contact gap's restitution (a play operator's width), and each play
    operator's initial output."""
    lines = []
    for name, values in (("model_restitution", pr.restitution), ("model_memory0", pr.memory0)):
        lines += ["__attribute__((unused))",
                  f"static double {name}(int k, const double *p) {{", "    (void)k; (void)p;"]
        for k, e in sorted(values.items()):
            what = f"a constant of {pr.labels.get(k, 'a contact')}"
            e = pr.ready(se.sympify(e), what)
            pr.check_symbols([e], what)
            lines.append(f"    if (k == {k}) return {_ccode(e, what)};")
        lines.append("    return 0.0;\n}")
    return "\n".join(lines)


def _reset_code(pr: _Printer, events, resets) -> str:
    lines = ["static void model_reset(int k, double t, double *x, const double *u,"
             " const double *p, const double *m) {",
             "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)k;"]
    for k, (ev, pairs) in enumerate(zip(events, resets)):
        if not pairs:
            continue
        pairs = [(i, pr.ready(pr.c(v), f"the reset of event {ev.label}")) for i, v in pairs]
        pr.check_symbols([v for _, v in pairs], f"the reset of event {ev.label}")
        lines.append(f"    if (k == {k}) {{")
        lines.append("        double xn[NX];")
        lines.append("        for (int i = 0; i < NX; i++) xn[i] = x[i];")
        lines.append(_block([(f"xn[{i}]", e) for i, e in pairs], indent="        ",
                            what=f"the reset of event {ev.label}"))
        lines.append("        for (int i = 0; i < NX; i++) x[i] = xn[i];")
        lines.append("    }")
    lines.append("}")
    return "\n".join(lines)


def _sample_code(pr: _Printer, samples, dt) -> str:
    """A sampled controller's clock and update (see next_sample in csrc/solvers.c): the
    period as an exact hexadecimal literal, and xn = x with each held state's new value,
    all computed from the values before the sample."""
    head = [f"#define NSAMPLE {len(samples)}",
            f"#define SAMPLE_DT {float(dt).hex() if samples else '0.0'}"]
    lines = [*head, "__attribute__((unused))",
             "static void model_sample(double t, const double *x, const double *u,"
             " const double *p, const double *m, double *xn) {",
             "    (void)t; (void)u; (void)p; (void)m;",
             "    for (int i = 0; i < NX; i++) xn[i] = x[i];"]
    if samples:
        pairs = [(i, pr.ready(pr.c(v), "the sampled update")) for i, v in samples]
        pr.check_symbols([v for _, v in pairs], "the sampled update")
        lines.append(_block([(f"xn[{i}]", e) for i, e in pairs], what="the sampled update"))
    lines.append("}")
    return "\n".join(lines)


def _inputs_code(signals: dict, nu: int) -> str:
    """C for u(t); the numbers of each signal are laid out in sp in input order."""
    # ts: a time inside the current input segment, for the signals' on/off decisions
    lines = ["static void model_inputs(double t, double ts, const double *sp, double *u,"
             " input_cb_t cb) {",
             "    (void)t; (void)ts; (void)sp; (void)u; (void)cb;"]
    params: list[float] = []
    for j in range(nu):
        sig = signals.get(j)
        if isinstance(sig, Signal) and sig.callback is not None:
            lines.append(f"    u[{j}] = cb({j}, t);")
        elif isinstance(sig, Signal):
            lines.append(f"    u[{j}] = {sig.c_expression(params)};")
        else:
            lines.append(f"    u[{j}] = 0.0;")
    lines.append("}")
    return "\n".join(lines)


def signal_parameters(signals: dict, nu: int) -> np.ndarray:
    """The run-time numbers of the signals, in the layout ``_inputs_code`` printed."""
    params: list[float] = []
    for j in range(nu):
        sig = signals.get(j)
        if isinstance(sig, Signal) and sig.callback is None:
            sig.c_expression(params)
    return np.asarray(params if params else [0.0], dtype=float)


def signal_structure(signals: dict, nu: int) -> str:
    return ";".join(signals[j].structure() if j in signals else "0" for j in range(nu))

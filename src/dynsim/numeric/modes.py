"""The model's symbols as C names, and its non-smooth functions as held modes.

Non-smooth functions of the dynamics (the right-hand side phi and the mass matrix E alike)
become *modes*: sign(z) -> m_k, |z| -> m_k z, Heaviside(z, h0) -> (1 + m_k)/2 +
(h0 - 1/2)(1 - m_k^2), Max/Min and Piecewise conditions a > b -> (m_k > 0), a >= b ->
(m_k >= 0) (and < , <= alike), with z (or a - b) a switching surface g_k = 0. Off the
surfaces m_k = sign(g_k) = +-1 and every rewrite equals the original function; on a surface
m_k = 0 gives each function its own value there (sign(0) = 0, Heaviside(0, h0) = h0, and a
condition holds there exactly when it is inclusive), which is what the solver's start on a
repelling surface is decided by (csrc/solvers.c, decide_surface). Between surfaces the
mode is held, so the integrator never evaluates across a kink; at a crossing the simulator
decides the new mode from the rates ``model_srate`` (dg_k/dt along the motion, printed by
codegen.py), or slides on the surface (Filippov). ``Eq(z, 0)`` reads the flag m[NG + k] "held
on surface k". Floor and ceiling are held integers, and the quantities the simulator holds
(:class:`dynsim.core.symbols.Held`: a relay's output, a contact's force, a play operator's
output) are surfaces of their own kinds (``_Printer.held``). Outputs read the dynamics'
modes, so a stuck contact reports the force that holds it.
"""

from __future__ import annotations

import re
from fractions import Fraction

import symengine as se
import sympy as sp

from ..core.algebra import _minmax_piecewise
from ..core.compat import Constant, PyFunction, RealMPFR, is_undefined_function
from ..core.errors import ModelError
from ..core.identity import identically_zero, reduced, varies
from .abi import SurfaceKind
from .literals import (
    _C_FUNCTIONS,
    _C_INT,
    _LITERAL,
    _NO_LAW,
    _PRINTED_EXACTLY,
    _THIRD,
    _constant_value,
    _is_heaviside,
    _literal,
    _to_float,
)

_NONSMOOTH = re.compile(r"\b(Abs|abs|sign|Heaviside|Piecewise|Max|Min|max|min|floor|ceiling)\(")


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
            if identically_zero(s - surface):
                return k, 1
            if identically_zero(s + surface):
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
        names = {str(v) for v in self.sub.values() if str(v).startswith("p[")}
        # a ratio that moves with the states is no constant: told at two points (cheap)
        if varies(a / b, fixed=[v for v in (a / b).free_symbols if str(v) in names]):
            return 0
        ratio = reduced(a / b)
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

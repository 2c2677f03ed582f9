"""The bridge between the user's SymPy expressions and the fast algebra backend.

Heavy differentiation runs in SymEngine on *plain* symbols: every coordinate q(t), its
velocity q'(t) and acceleration q''(t), every parameter, input and t itself is replaced by
a backend symbol with a unique private name. Results convert back to the user's own SymPy
objects only at the user-facing edge (printing, ``.mass_matrix``), through the inverse map,
so assumptions (positive parameters, real coordinates) survive the round trip.

Every value that enters the backend (an operating point M*g/K, a parameter value, an
input) goes through the same table (:meth:`SymbolTable.sympify`), so it holds the model's
own symbols; a second symbol under a name already used (Symbol('M') beside the positive M)
is refused. Non-smooth functions are written in forms SymEngine holds natively
(:func:`rewrite_nonsmooth`: Heaviside, Min/Max as Piecewise, Mod/frac with floor) and are
differentiated by the rules that hold away from their jumps (:func:`diff`).

When an expression holds something SymEngine cannot represent, or would keep as an opaque
Python function that substitution and differentiation do not enter (besselj, DiracDelta,
sinc, ...), the whole model falls back to SymPy for its algebra: slower, never wrong.
"""

from __future__ import annotations

import itertools
import pickle
import weakref
from collections.abc import Sequence

import numpy as np
import symengine as se
import sympy as sp
from sympy.core.function import AppliedUndef

from .compat import PyFunction, addsort, mulsort
from .errors import ModelError, NeedsSymPy
from .sparse import SparseRows
from .symbols import Input, Multiplier, t

_SERIAL = itertools.count()


class _Atom(se.Symbol):
    """A SymEngine symbol that converts back to the user's own SymPy atom.

    SymEngine keeps the Python object of a Symbol subclass inside its expressions, so the
    conversion of a whole result to SymPy yields q(t), q'(t) and positive parameters
    directly, with no substitution pass over the (large) SymPy tree.

    With ``store_pickle`` SymEngine holds the symbol as its pickle (no reference cycle
    through the C++ object) and unpickles it each time the symbol comes back to Python
    (every ``free_symbols``, ``args``): the pickle names :func:`_atom_named`, which returns
    the live object of that name (its user atom's pickle compared), so that costs a
    dictionary lookup instead of rebuilding the user's SymPy atom (about 20 us a symbol).
    """

    def __init__(self, name: str, user):
        # the user's atom first: with store_pickle SymEngine pickles the symbol itself
        # (its __reduce__) at construction, so that expressions holding it pickle (a saved
        # model)
        self.user = user
        self._user_pickle = pickle.dumps(user)
        super().__init__(name, store_pickle=True)
        _LIVE[name] = self

    def __reduce__(self):
        return (_atom_named, (self.name, self._user_pickle))

    def _sympy_(self):
        return self.user


#: the live atoms by name (weakly: an atom lives as long as its table or expressions do)
_LIVE: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def _atom_named(name: str, user_pickle: bytes) -> _Atom:
    """The atom an unpickled symbol stands for: the live one of that name when it is the
    same user atom (a saved model loaded in another process builds its own)."""
    atom = _LIVE.get(name)
    if atom is not None and atom._user_pickle == user_pickle:
        return atom
    return _Atom(name, pickle.loads(user_pickle))


class SymbolTable:
    """A bijection between the user's SymPy atoms and plain backend symbols.

    ``x[i]``, ``v[i]``, ``a[i]`` are the backend symbols of q_i, q_i' and q_i''; ``time``
    is t. Parameters and inputs get symbols the first time they are met.
    """

    def __init__(self, coordinates: Sequence[sp.Expr], backend: str = "auto"):
        self.coordinates = list(coordinates)
        self._is_coordinate = frozenset(self.coordinates)  # membership in O(1), not O(n)
        self._plain_of: dict[sp.Basic, sp.Symbol] = {}
        self._user_of: dict[sp.Symbol, sp.Basic] = {}
        self._backend_syms: dict[str, object] = {}
        self._se_plain: dict = {}
        self._user_by_backend_name: dict[str, sp.Basic] = {}
        self._by_name: dict[str, sp.Symbol] = {}  # user symbols by name (see _check_name)
        self._memo: dict = {}
        self._counter = 0
        self.piecewise = False  # set once an expression with Piecewise is converted
        self.nonsmooth = False  # set once sign, Abs, floor, ceiling or DiracDelta is
        # "auto" is optimistic: SymEngine, until an expression it cannot hold raises
        # NeedsSymPy and the describer rebuilds on SymPy (see :func:`on_best_backend`)
        self.backend = "symengine" if backend == "auto" else backend
        self.time = self._register(t, "_t")
        self.x, self.v, self.a = [], [], []
        for i, q in enumerate(self.coordinates):
            self.x.append(self._register(q, f"_x{i}"))
            # Derivative() directly: q.diff(t) costs far more through its dispatch.
            self.v.append(self._register(sp.Derivative(q, t), f"_v{i}"))
            self.a.append(self._register(sp.Derivative(q, (t, 2)), f"_a{i}"))

    # -- registration ---------------------------------------------------------------------
    def _register(self, atom: sp.Basic, name: str | None = None):
        if atom in self._plain_of:
            return self._backend_syms[self._plain_of[atom].name]
        if name is None:
            name = f"_p{self._counter}"
            self._counter += 1
        plain = sp.Symbol(name)
        if isinstance(atom, sp.Symbol) and not isinstance(atom, sp.Dummy):
            self._by_name.setdefault(atom.name, atom)
        self._plain_of[atom] = plain
        self._user_of[plain] = atom
        if self.backend == "symengine":
            # Globally unique names: SymPy's cache compares SymEngine symbols by name, so a
            # name reused by another table could return that table's atoms.
            sym = _Atom(f"{name}_{next(_SERIAL)}", atom)
            self._se_plain[se.Symbol(name)] = sym
        else:
            sym = plain
        self._backend_syms[name] = sym
        self._user_by_backend_name[str(sym)] = atom
        return sym

    def _check_name(self, sym, what: str) -> None:
        """Refuse a second, different symbol under a name already in use.

        Symbol('M') and Symbol('M', positive=True) are different SymPy objects that print
        alike: a model holding both would show residuals such as K*M*g - K*M*g that never
        cancel, and params={"M": ...} would set only one of them.
        """
        if isinstance(sym, sp.Dummy) or not isinstance(sym, sp.Symbol):
            return
        other = self._by_name.get(sym.name)
        if other is not None and other != sym:
            def told(a):
                # the assumptions as given (positive=True), not all they imply
                given = dict(getattr(a, "_assumptions_orig", None) or a.assumptions0)
                given.pop("commutative", None)
                kind = type(a).__name__
                return f"{kind}({a.name!r}{''.join(f', {k}={v}' for k, v in given.items())})"

            raise ModelError(
                f"{what} holds a symbol {sym.name} that is not the model's {sym.name}: "
                f"{told(sym)} beside {told(other)}. They print alike but are different "
                "symbols; use the same object everywhere (ds.parameters(...) once, or the "
                "model's own from .parameters)"
            )

    def register_symbol(self, sym: sp.Symbol, name: str | None = None):
        """Give a user symbol (a multiplier, a new state) a backend twin; return the twin."""
        if sym not in self._plain_of:
            self._check_name(sym, f"the symbol {sym}")
        return self._register(sym, name)

    def backend_of(self, atom: sp.Basic):
        """The backend symbol standing for a user atom already registered."""
        return self._backend_syms[self._plain_of[atom].name]

    def user_of(self, backend_symbol) -> sp.Basic | None:
        """The user atom behind a backend symbol (None for a symbol not in the table)."""
        return self._user_by_backend_name.get(str(backend_symbol))

    @property
    def atoms(self) -> list:
        """Every user atom registered (time, coordinates and their rates, symbols)."""
        return list(self._plain_of)

    def symbols_of_kind(self, kind: type) -> list[sp.Symbol]:
        return [u for u in self._plain_of if isinstance(u, kind)]

    @property
    def parameters(self) -> list[sp.Symbol]:
        """User symbols met so far that are neither time, coordinates nor inputs."""
        out = []
        for atom in self._plain_of:
            internal = isinstance(atom, Input | Multiplier)
            if isinstance(atom, sp.Symbol) and atom != t and not internal:
                out.append(atom)
        return sorted(out, key=lambda s: s.name)

    @property
    def inputs(self) -> list[Input]:
        return sorted(self.symbols_of_kind(Input), key=lambda s: s.name)

    # -- conversion -----------------------------------------------------------------------
    def sum_to_backend(self, expr, what: str = "an expression"):
        """:meth:`to_backend` term by term for a large sum (an energy of many parts): the
        conversion of each term is local, and the backend adds them in one step, where
        substituting into the whole SymPy sum would rebuild (and re-sort) it."""
        e = sp.sympify(expr)
        if not isinstance(e, sp.Add) or len(e.args) < 64:
            return self.to_backend(e, what)
        terms = [self.to_backend(term, what) for term in e.args]
        if self.backend == "symengine":
            return se.Add(*terms)
        return sp.Add(*terms)

    def to_backend(self, expr, what: str = "an expression"):
        """Convert a user expression to the backend, naming ``what`` in any error.

        Every value that enters the backend comes through here (see :meth:`sympify`), so a
        symbol always maps to the one backend twin of the user's own atom. Functions that
        SymEngine would keep opaque (a Python function it neither substitutes into nor
        differentiates) are first rewritten in terms it holds natively (see
        :func:`rewrite_nonsmooth`); any that remain send the model to SymPy
        (:class:`NeedsSymPy`).
        """
        expr = rewrite_nonsmooth(sp.sympify(expr))
        derivs = expr.atoms(sp.Derivative)
        if any(not isinstance(d.expr, AppliedUndef) for d in derivs):
            # An unevaluated derivative of a compound expression: evaluate it first.
            expr = rewrite_nonsmooth(expr.doit())
            derivs = expr.atoms(sp.Derivative)
        repl: dict[sp.Basic, sp.Symbol] = {}
        for d in derivs:
            base = d.expr
            order = sum(c for v, c in d.variable_count)
            if base not in self._is_coordinate or any(v != t for v, _ in d.variable_count):
                raise ModelError(
                    f"{what} contains {d}, a derivative of something that is not a coordinate; "
                    f"the coordinates are {_names(self.coordinates)}"
                )
            if order > 2:
                raise ModelError(
                    f"{what} contains {d}, a derivative of order {order}; equations of motion "
                    "may hold at most accelerations (second derivatives)"
                )
            repl[d] = self._plain_of[d]
        for f in expr.atoms(AppliedUndef):
            if f in self._is_coordinate:
                repl[f] = self._plain_of[f]
            elif f.has(t):
                raise ModelError(
                    f"{what} contains {f}, a function of time that is not among the "
                    f"coordinates {_names(self.coordinates)}; add it to coordinates=[...] "
                    "or declare it as an input with ds.inputs(...)"
                )
        # sorted: registration order fixes private names, and through them the generated
        # code, which must not depend on Python's hash seed (the compile cache is keyed by it)
        for s in sorted(expr.free_symbols, key=str):
            if s not in self._plain_of:
                self._check_name(s, what)
                self._register(s)
            repl.setdefault(s, self._plain_of[s])
        plain = expr.xreplace(repl)
        kinds = {type(a) for a in plain.atoms(sp.Piecewise, *_STEPS_SP, sp.DiracDelta)}
        if sp.Piecewise in kinds:
            self.piecewise = True
        if kinds - {sp.Piecewise}:
            self.nonsmooth = True
        if self.backend == "symengine":
            try:
                with _deep_recursion():
                    converted = se.sympify(plain)
            except RecursionError:
                raise ModelError(
                    f"{what} is nested too deeply to convert (more than {_DEEP} levels of "
                    "functions of functions); introduce intermediate states or simplify it"
                ) from None
            except Exception as exc:  # SymEngine raises several kinds for SymPy classes
                bad = _unconvertible(plain)
                if bad is None:
                    raise NeedsSymPy(what, str(exc)) from exc
                raise NeedsSymPy(what, str(bad.xreplace(self._user_of)),
                                 _why_not(bad)) from exc
            opaque = converted.atoms(PyFunction)
            if not opaque:
                # functions SymEngine holds but cannot differentiate (zeta): SymPy can
                opaque = {f for f in converted.atoms(se.Function) if not _differentiable(f)}
            if opaque:
                # xreplace, subs and diff do not enter a PyFunction: the model's symbols
                # inside it would be lost. SymPy holds these functions exactly.
                shown = ", ".join(sorted(str(self._to_sympy_plain(f)) for f in opaque))
                raise NeedsSymPy(what, shown, "SymEngine would keep it as an opaque function "
                                 "that substitution and differentiation do not enter")
            # the symbols it holds only: a dict of every registered symbol would cost
            # O(model) per conversion (SymEngine copies it)
            table = self._se_plain
            return converted.xreplace({s: table[s] for s in converted.free_symbols
                                       if s in table})
        return plain

    def _to_sympy_plain(self, e):
        """A SymEngine object as SymPy with the table's private names replaced by the user's."""
        out = sp.sympify(e)
        return out.xreplace({p: u for p, u in self._user_of.items() if p in out.free_symbols})

    def to_sympy(self, expr) -> sp.Expr:
        """Convert a backend expression back to the user's SymPy objects.

        SymEngine shares repeated subexpressions (the sums of a pendulum's link
        velocities recur in every forcing term); converting each distinct subtree once,
        remembered across calls, is 1.5x faster than SymEngine's own conversion.
        """
        if self.backend == "symengine":
            with _deep_recursion():
                return self._from_symengine(expr)
        return expr.xreplace(self._user_of)

    def _from_symengine(self, e):
        return user_expression(e, self._memo)

    def adopt(self, expr, what: str = "an expression"):
        """A SymEngine expression over :class:`BackendAtom` s of another origin (the
        kinematics of :mod:`dynsim.describe.bodies`) in this table's backend symbols.

        Each atom stands for a user atom (q(t), q'(t), a parameter, t), which is registered
        here as :meth:`to_backend` would (so a second symbol under a used name is still
        refused); the expression is renamed by one SymEngine xreplace, with no SymPy tree
        built. A SymPy expression goes through :meth:`to_backend`.
        """
        if not isinstance(expr, se.Basic):
            return self.to_backend(expr, what)
        if self.backend != "symengine":
            return self.to_backend(user_expression(expr, {}), what)
        rename = {}
        for s in expr.free_symbols:
            user = getattr(s, "user", None)
            if user is None:  # a plain SymEngine symbol: no user atom to map it to
                return self.to_backend(user_expression(expr, {}), what)
            mine = (self._backend_syms[self._plain_of[user].name] if user in self._plain_of
                    else self.to_backend(user, what))
            if mine != s:
                rename[s] = mine
        if not rename:  # already this table's (made here, its kinds already noted)
            return expr
        # (a Python-level traversal: only for what comes from elsewhere, the kinematics)
        if expr.atoms(se.Piecewise):
            self.piecewise = True
        if expr.atoms(se.Abs, se.sign, se.floor, se.ceiling):
            self.nonsmooth = True
        return expr.xreplace(rename)

    def matrix_to_sympy(self, rows) -> sp.Matrix:
        if isinstance(rows, SparseRows):  # only the entries it holds
            out = sp.zeros(len(rows), rows.ncols)
            for i, j, e in rows.entries():
                out[i, j] = self.to_sympy(e)
            return out
        # the zeros that fill a large sparse matrix, without a conversion each
        return sp.Matrix([[sp.S.Zero if e.is_Number and e.is_zero else self.to_sympy(e)
                           for e in row] for row in rows])

    def solve(self, exprs, unknowns) -> list[dict]:
        """sympy.solve of backend expressions = 0 for backend symbols; solutions in backend.

        The solve runs over plain real symbols, so that q(t) and q'(t) are not confused.
        """
        plain_of = {u: sp.Symbol(p.name, real=True) for u, p in self._plain_of.items()}
        eqs = [self.to_sympy(e).xreplace(plain_of) for e in exprs]
        syms = [plain_of[self.user_of(u)] for u in unknowns]
        sols = sp.solve(eqs, syms, dict=True)
        back = {v: k for k, v in plain_of.items()}
        return [
            {u: self.to_backend(sol[s].xreplace(back)) for u, s in zip(unknowns, syms) if s in sol}
            for sol in sols
        ]

    def diff(self, expr, sym):
        """d expr / d sym; see :func:`diff` (the clean-ups run only for non-smooth models)."""
        if self.nonsmooth or self.piecewise:
            return diff(expr, sym)
        return expr.diff(sym)

    def sympify(self, value, what: str = "a value", error: type[ModelError] = ModelError):
        """A user value (a number or an expression in the user's symbols) in the backend.

        Expressions go through :meth:`to_backend`, so ``M*g/K`` given as an operating point
        holds the model's own twins of M, g and K (a bare ``se.sympify`` would make new,
        unrelated symbols of the same names). A value that is not finite (NaN, +-inf) is an
        ``error`` naming ``what``: it would silently turn every result into NaN.
        """
        if isinstance(value, bool):
            value = int(value)
        if isinstance(value, int | float | np.integer | np.floating):
            if not np.isfinite(value):
                raise error(f"{what} is {value}: give a finite number")
            if self.backend == "symengine":
                return se.Integer(int(value)) if isinstance(value, int | np.integer) else \
                    se.RealDouble(float(value))
            return sp.sympify(value)
        try:
            expr = sp.sympify(value)
        except (sp.SympifyError, TypeError, ValueError) as exc:
            raise error(f"{what} is {value!r}, which is neither a number nor an expression") \
                from exc
        if isinstance(value, str) and not (isinstance(expr, sp.Expr) and expr.is_number):
            # a string is read as a number ('9.81', '1/3'); parsed as an expression it
            # would make symbols out of typing errors ('fast!' is factorial(fast))
            raise error(f"{what} is {value!r}, which is neither a number nor an expression")
        if not isinstance(expr, sp.Expr):
            raise error(f"{what} is {value!r}, which is not a number or an expression")
        if expr.has(sp.nan, sp.zoo, sp.oo, sp.S.NegativeInfinity):
            raise error(f"{what} is {expr}: give a finite value")
        if expr.is_number and expr.is_real is False:
            raise error(f"{what} is {expr}, not a real number")
        try:
            return self.to_backend(expr, what)
        except NeedsSymPy:
            if not expr.is_number:
                raise
            # a number such as besselj(0, 1): its value is all the model needs
            return self.to_backend(sp.Float(expr.evalf(17), 17), what)


_DEEP = 4000


class _deep_recursion:
    """Room for the converters' recursion on deeply nested expressions (sin(sin(...)))

    SymEngine's conversion from SymPy recurses about four Python frames per level, so the
    default limit of 1000 stops at depth ~250; a nesting that deep is legitimate.
    """

    def __enter__(self):
        import sys

        self.before = sys.getrecursionlimit()
        sys.setrecursionlimit(max(self.before, 4 * _DEEP + 1000))

    def __exit__(self, *exc):
        import sys

        sys.setrecursionlimit(self.before)
        return False


_DIFFERENTIABLE: dict = {}


def _differentiable(f) -> bool:
    """True when SymEngine differentiates functions of f's kind (tested once per kind)."""
    kind = type(f)
    if kind in _STEPS_SE or isinstance(f, PyFunction):
        return kind in _STEPS_SE  # frozen by diff; a PyFunction is never differentiable
    known = _DIFFERENTIABLE.get(kind)
    if known is None:
        try:
            syms = [se.Symbol(f"_probe{k}") for k in range(len(f.args))]
            g = f.func(*syms)
            known = not any(g.diff(s).atoms(se.Derivative) for s in syms)
        except Exception:  # noqa: BLE001 - a constructor that refuses symbols: assume so
            known = True
        _DIFFERENTIABLE[kind] = known
    return known


#: Functions that are piecewise constant: their derivative is 0 away from their jumps.
_STEPS_SP = (sp.sign, sp.Abs, sp.floor, sp.ceiling)
_STEPS_SE = (se.sign, se.Abs, se.floor, se.ceiling)


_NONFINITE = (sp.nan, sp.zoo, sp.oo, sp.S.NegativeInfinity)


def nonfinite_term(expr) -> sp.Basic | None:
    """The first NaN or infinity (sp.nan, sp.oo, -sp.oo, sp.zoo) in a user expression,
    or None. SymPy folds such a coefficient into the whole term (nan*p**2/2 + q**2/2 is
    nan, and its derivatives are 0: a model without motion), so it must be caught in what
    the user wrote, before anything is derived from it. A NaN that is a Piecewise's value
    (the "no law here" guard of a switched model, :func:`dynsim.control.switched.Switched`) is a
    statement about where the model holds, not a coefficient, and is left alone."""
    if not isinstance(expr, sp.Basic):
        return None
    stack = [expr]
    while stack:
        e = stack.pop()
        if e in _NONFINITE:
            return e
        if isinstance(e, sp.Piecewise):
            for value, cond in e.args:
                if value is not sp.nan:
                    stack.append(value)
                stack.append(cond)
        elif not e.is_Atom:
            stack.extend(e.args)
    return None


def refuse_nonfinite(expr, what: str) -> None:
    """A ModelError naming ``what`` when it holds NaN or an infinity (see
    :func:`nonfinite_term`)."""
    bad = nonfinite_term(expr)
    if bad is None:
        return
    shown = (f"is {bad}: SymPy folds a term with a NaN or infinite coefficient into the "
             "whole expression" if bad == expr else f"= {expr} holds {bad}, NaN or an infinity")
    raise ModelError(f"{what} {shown} (a coefficient such as sp.nan, sp.oo or 1/0): give "
                     "finite coefficients or symbols")


def rewrite_nonsmooth(expr: sp.Basic) -> sp.Basic:
    """Non-smooth functions in the forms both backends hold natively, with the same maths.

    * Heaviside(z, H0) -> Piecewise((0, z < 0), (1, z > 0), (H0, True)), H0 = 1/2 by
      default as in SymPy. The simulator holds each condition as a mode, exactly as it
      holds Heaviside(z) = (1 + sign(z))/2; SymEngine keeps Heaviside opaque.
    * Max/Min -> two-branch Piecewise (SymEngine leaves d/dx Max(...) unevaluated).
    * ITE(a, b, c) -> (a & b) | (~a & c) (SymEngine has no if-then-else condition).
    * frac(z) -> z - floor(z) and Mod(a, b) -> a - b floor(a/b) (their definitions for real
      arguments; floor is native to SymEngine and C, Mod and frac are not).

    sign, Abs, floor and ceiling stay as they are: :func:`diff` knows their derivatives.
    """
    found = {type(a) for a in expr.atoms(sp.Heaviside, sp.Max, sp.Min, sp.frac, sp.Mod,
                                         sp.ITE)}
    if not found:  # one traversal for the common case
        return expr
    if sp.ITE in found:  # SymEngine has no ITE: ITE(a, b, c) = (a & b) | (~a & c)
        expr = expr.replace(lambda e: isinstance(e, sp.ITE),
                            lambda e: sp.Or(sp.And(e.args[0], e.args[1]),
                                            sp.And(sp.Not(e.args[0]), e.args[2])))
    if sp.Heaviside in found:
        expr = expr.replace(lambda e: isinstance(e, sp.Heaviside), _heaviside_piecewise)
    if sp.Max in found or sp.Min in found:
        expr = expr.replace(lambda e: isinstance(e, sp.Max | sp.Min), _minmax_piecewise)
    if sp.frac in found:
        expr = expr.replace(lambda e: isinstance(e, sp.frac), lambda e: e.args[0] - sp.floor(
            e.args[0]))
    if sp.Mod in found:
        expr = expr.replace(lambda e: isinstance(e, sp.Mod),
                            lambda e: e.args[0] - e.args[1] * sp.floor(e.args[0] / e.args[1]))
    return expr


def _heaviside_piecewise(node):
    z = node.args[0]
    h0 = node.args[1] if len(node.args) > 1 and node.args[1] is not None else sp.S.Half
    return sp.Piecewise((0, z < 0), (1, z > 0), (h0, True))


def _sympy_add(args):
    """sympy.Add of the converted terms of a SymEngine Add, built directly when SymPy's
    flatten would only sort them.

    SymEngine's Add is canonical (like terms collected, one rational coefficient, no
    nested sums), so in the common case SymPy's flatten merely re-sorts: sorting with its
    own key and building the node with ``_from_args`` gives the identical object at half
    the cost. Anything else (floats, a lone term, a nested Add) takes the full constructor.
    """
    nums = [a for a in args if a.is_Number]
    rest = [a for a in args if not a.is_Number]
    if (addsort is not None and len(rest) > 1 and len(nums) <= 1
            and all(a.is_Rational for a in nums) and not any(a.is_Add for a in rest)
            and not any(a.is_Mul and a.args[0].is_Number and not a.args[0].is_Rational
                        for a in rest)):
        addsort(rest)
        if nums and nums[0] != 0:
            rest.insert(0, nums[0])
        return sp.Add._from_args(rest)
    return sp.Add(*args)


def _sympy_mul(args):
    """sympy.Mul of the converted factors of a SymEngine Mul (see :func:`_sympy_add`).

    A single factor beside a number goes through the constructor, since SymPy distributes
    a rational over a sum (2*(x + y) -> 2*x + 2*y); so do numeric powers and nested Muls.
    """
    nums = [a for a in args if a.is_Number]
    rest = [a for a in args if not a.is_Number]
    if (mulsort is not None and len(rest) > 1 and len(nums) <= 1
            and all(a.is_Rational for a in nums)
            and not any(a.is_Mul or (a.is_Pow and a.base.is_Number) for a in rest)):
        mulsort(rest)
        if nums and nums[0] != 1:
            rest.insert(0, nums[0])
        return sp.Mul._from_args(rest)
    return sp.Mul(*args)


#: A SymEngine symbol standing for a user atom (``.user``): what other stages build
#: SymEngine expressions over (the kinematics), for a table to :meth:`SymbolTable.adopt`.
BackendAtom = _Atom


def user_expression(e, memo: dict):
    """A SymEngine expression as the user's SymPy objects (each :class:`BackendAtom` its
    ``user``), converting each distinct subtree once (``memo``, shared across calls);
    1.5x faster than SymEngine's own conversion, see :func:`_sympy_add`."""
    r = memo.get(e)
    if r is not None:
        return r
    if isinstance(e, _Atom):
        r = e.user
    elif isinstance(e, se.Add):
        r = _sympy_add([user_expression(a, memo) for a in e.args])
    elif isinstance(e, se.Mul):
        r = _sympy_mul([user_expression(a, memo) for a in e.args])
    elif isinstance(e, se.Pow):
        b, x = e.args
        r = sp.Pow(user_expression(b, memo), user_expression(x, memo))
    elif isinstance(e, se.sin):
        r = sp.sin(user_expression(e.args[0], memo))
    elif isinstance(e, se.cos):
        r = sp.cos(user_expression(e.args[0], memo))
    else:
        r = sp.sympify(e)
    memo[e] = r
    return r


def _minmax_piecewise(node):
    """Max/Min as two-branch Piecewise whose conditions hold no Piecewise (SymPy's own
    rewrite yields ITE conditions for nested Min/Max, which SymEngine cannot hold)."""
    is_max = isinstance(node, sp.Max)

    def pair(a, b):
        if isinstance(a, sp.Piecewise):
            return sp.Piecewise(*[(pair(e, b), c) for e, c in a.args])
        if isinstance(b, sp.Piecewise):
            return sp.Piecewise(*[(pair(a, e), c) for e, c in b.args])
        return sp.Piecewise((a, a >= b if is_max else a <= b), (b, True))

    args = list(node.args)
    acc = args[0]
    for b in args[1:]:
        acc = pair(acc, b)
    return acc


def diff(expr, sym):
    """d expr / d sym in either backend, for expressions that may hold non-smooth terms.

    Away from their jumps and kinks, d sign(z) = d floor(z) = d ceiling(z) = 0 and
    d|z| = sign(z) dz; neither backend applies these rules (SymEngine leaves
    Derivative(sign(z), x) unevaluated, SymPy returns DiracDelta or re/im terms), so the
    functions are frozen as constants (|z| as z times the constant sign(z)) for the
    differentiation. The value on a jump or kink itself is a one-sided choice the caller
    must make (see :func:`dynsim.analysis.linearize`).

    SymEngine differentiates Piecewise branch by branch and leaves the result as
    Piecewise((0, c), (0, True)) rather than 0; collapsing Piecewise nodes whose branches
    all agree keeps mass matrices and Jacobians free of such dead terms.
    """
    if not expr.has(sym):
        return expr * 0
    steps = expr.atoms(*(_STEPS_SE if isinstance(expr, se.Basic) else _STEPS_SP))
    if steps:
        frozen, back = _freeze(expr, steps)
        d = frozen.diff(sym).xreplace(back)
    else:
        d = expr.diff(sym)
    if isinstance(d, se.Basic):
        repl = {}
        for pw in d.atoms(se.Piecewise):
            values = pw.args[0::2]
            if all(v == values[0] for v in values[1:]):
                repl[pw] = values[0]
        if repl:
            d = d.xreplace(repl)
    return d


def _freeze(expr, steps):
    """expr with each sign/floor/ceiling node a constant symbol and |z| as z times one.

    Inner nodes are frozen first (smaller nodes first), so an Abs around a sign keeps the
    inner constant. Returns (frozen expression, constant -> original function).
    """
    sym_engine = isinstance(expr, se.Basic)
    lib = se if sym_engine else sp
    repl, back = {}, {}
    for k, node in enumerate(sorted(steps, key=lambda e: (len(str(e)), str(e)))):
        c = lib.Symbol(f"_frozen{k}_{next(_SERIAL)}")
        arg = node.args[0].xreplace(repl) if repl else node.args[0]
        if isinstance(node, lib.Abs):
            repl[node] = arg * c
            back[c] = lib.sign(node.args[0])
        else:
            repl[node] = c
            back[c] = node
    return expr.xreplace(repl), back


def terms_of(expr) -> tuple:
    """The terms of a sum (its args), or the expression alone: in either backend (the class
    is told by name, since SymEngine's and SymPy's Add are different types)."""
    return tuple(expr.args) if type(expr).__name__ == "Add" else (expr,)


def compact(expr):
    """expr expanded when that makes it shorter (the Euler-Lagrange terms cancel in part).

    Expansion is cheap in SymEngine and often halves a forcing term; the length check
    guards against the blow-up of expanding a power of a sum.
    """
    if not isinstance(expr, se.Basic):
        return expr
    if _expanded_terms(expr, {}) > _EXPAND_UP_TO:
        # a product of sums under nested quotients (multipliers solved symbolically) would
        # expand past memory: a quaternion body's reached 22 GB; keep it as it is
        return expr
    e = se.expand(expr)
    if e == expr:
        return expr
    ops = se.count_ops(expr)
    if ops > _COMPACT_BY_OPS:  # printing a large expression twice costs 10x count_ops
        return e if se.count_ops(e) < ops else expr
    return e if len(str(e)) < len(str(expr)) else expr


#: `compact` leaves an expression alone when its expansion would have more terms than this.
_EXPAND_UP_TO = 200_000


def _expanded_terms(e, memo: dict) -> int:
    """An upper estimate of the number of terms of se.expand(e), capped just above
    :data:`_EXPAND_UP_TO`: sums add, products multiply, a positive integer power of a sum
    raises, anything else (a function, a negative power) is one term."""
    r = memo.get(e)
    if r is not None:
        return r
    cap = _EXPAND_UP_TO + 1
    if isinstance(e, se.Add):
        r = 0
        for a in e.args:
            r = min(r + _expanded_terms(a, memo), cap)
    elif isinstance(e, se.Mul):
        r = 1
        for a in e.args:
            r = min(r * _expanded_terms(a, memo), cap)
    elif isinstance(e, se.Pow):
        base, power = e.args
        r = 1
        if isinstance(base, se.Add) and isinstance(power, se.Integer) and int(power) > 0:
            r = min(_expanded_terms(base, memo) ** min(int(power), 64), cap)
    else:
        r = 1
    memo[e] = r
    return r


#: Above this many operations `compact` compares operation counts, below it the printed
#: lengths (as it always did: the small models' generated code, and so their digits, stay).
_COMPACT_BY_OPS = 2000


def _unconvertible(plain):
    """The smallest subexpression SymEngine cannot convert (children before parents), or
    None; only on the error path, so the repeated conversions cost nothing in general."""
    for node in sp.postorder_traversal(plain):
        if node.is_Atom or not isinstance(node, sp.Expr | sp.logic.boolalg.Boolean):
            continue  # a Tuple of integration limits is part of its Integral
        try:
            se.sympify(node)
        except Exception:  # noqa: BLE001 - SymEngine raises several kinds
            return node
    return None


def _why_not(node) -> str:
    if isinstance(node, sp.Integral):
        return "an integral that SymPy could not do in closed form"
    if isinstance(node, sp.Sum | sp.Product):
        return "an unevaluated sum or product"
    return f"SymEngine has no {type(node).__name__}"


def on_best_backend(build):
    """``build(backend)`` on SymEngine, or on SymPy when the model needs it: slower, never
    wrong."""
    try:
        return build("symengine")
    except NeedsSymPy:
        return build("sympy")


def _names(objs) -> str:
    return ", ".join(display_name(o) for o in objs)


def display_name(obj) -> str:
    """The name a user gave a coordinate (``x`` for ``x(t)``) or a symbol."""
    if isinstance(obj, AppliedUndef):
        return obj.func.__name__
    if isinstance(obj, sp.Derivative) and isinstance(obj.expr, AppliedUndef):
        order = sum(c for _, c in obj.variable_count)
        return obj.expr.func.__name__ + ("_dot" if order == 1 else "_ddot")
    return str(obj)

"""Generate the C source of one model: right-hand side, Jacobian, outputs, events, inputs.

The model E(x) x' = phi(x, u, t) is printed with common subexpressions shared (SymEngine's
cse) and joined to the integrators of ``csrc/solvers.c`` in one translation unit, so the
compiler inlines the model into the whole integration loop.

Non-smooth functions of the dynamics become *modes*: sign(z) -> m_k, |z| -> m_k z,
Heaviside(z) -> (1 + m_k)/2, Max/Min and Piecewise conditions a > b -> (m_k > 0), with
z (or a - b) a switching surface g_k = 0. Between surfaces the mode is held, so the
integrator never evaluates across a kink; at a crossing the event machinery flips m_k.
Later mode logic (stick/slip, backlash, switching converters) plugs into the same surfaces.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import symengine as se
import sympy as sp

from ..algebra import compact, diff
from ..errors import ModelError
from ..signals import Signal, _Callable
from ..symbols import Input, Multiplier, t

_NONSMOOTH = re.compile(r"\b(Abs|abs|sign|Heaviside|Piecewise|Max|Min|max|min)\(")


@dataclass
class ModelCode:
    """The C source of a model and what the runner needs to feed it."""

    source: str
    jacobian_source: str
    nx: int
    nu: int
    np: int
    ny: int
    ng: int
    nev: int
    parameters: list
    surfaces: list = field(default_factory=list)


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


class _Printer:
    """Names of the C variables standing for the model's symbols."""

    def __init__(self, model, parameters):
        table = model.table
        self.sub = {}
        for i, x in enumerate(model._x):
            self.sub[x] = se.Symbol(f"x[{i}]")
        for j, u in enumerate(model._u):
            self.sub[u] = se.Symbol(f"u[{j}]")
        for k, p in enumerate(parameters):
            self.sub[table.backend_of(p)] = se.Symbol(f"p[{k}]")
        self.sub[table.time] = se.Symbol("t")
        self.table = table
        self.surfaces: list = []

    def c(self, e):
        """Backend expression -> SymEngine over the C names (modes not yet introduced)."""
        return se.sympify(e).xreplace(self.sub)

    def check_symbols(self, exprs, what: str):
        allowed = {str(v) for v in self.sub.values()}
        allowed |= {f"m[{k}]" for k in range(len(self.surfaces))}
        for e in exprs:
            for s in e.free_symbols:
                name = str(s)
                if name not in allowed and not name.startswith("f["):
                    user = self.table.user_of(s)
                    shown = user if user is not None else name
                    raise ModelError(
                        f"{what} contains {shown}, which is neither a state, an input nor a "
                        "parameter of this model"
                    )

    # -- modes -----------------------------------------------------------------------------
    def with_modes(self, e):
        """Replace non-smooth functions by held modes, registering switching surfaces."""
        if not _NONSMOOTH.search(str(e)):
            return e
        expr = sp.sympify(e)
        out = self._rewrite(expr)
        return se.sympify(out)

    def _mode(self, surface) -> sp.Symbol:
        surface = sp.sympify(surface)
        for k, s in enumerate(self.surfaces):
            if sp.simplify(s - surface) == 0:
                return sp.Symbol(f"m[{k}]")
            if sp.simplify(s + surface) == 0:
                return -sp.Symbol(f"m[{k}]")
        self.surfaces.append(surface)
        return sp.Symbol(f"m[{len(self.surfaces) - 1}]")

    def _relational(self, rel):
        if isinstance(rel, sp.And | sp.Or | sp.Not):
            return rel.func(*[self._relational(a) for a in rel.args])
        if rel in (sp.true, sp.false):
            return rel
        if isinstance(rel, sp.StrictGreaterThan | sp.GreaterThan):
            return sp.StrictGreaterThan(self._mode(self._rewrite(rel.lhs - rel.rhs)), 0)
        if isinstance(rel, sp.StrictLessThan | sp.LessThan):
            return sp.StrictLessThan(self._mode(self._rewrite(rel.lhs - rel.rhs)), 0)
        raise ModelError(
            f"the condition {rel} cannot switch a simulated model: write it with <, <=, > or >="
        )

    def _rewrite(self, e):
        if e.is_Atom:
            return e
        if isinstance(e, sp.Piecewise):
            return sp.Piecewise(*[(self._rewrite(v), self._relational(c)) for v, c in e.args])
        if isinstance(e, sp.Max | sp.Min):
            from ..algebra import _minmax_piecewise

            return self._rewrite(_minmax_piecewise(e))
        args = [self._rewrite(a) for a in e.args]
        if isinstance(e, sp.sign):
            return self._mode(args[0])
        if isinstance(e, sp.Abs):
            return self._mode(args[0]) * args[0]
        if isinstance(e, sp.Heaviside):
            return (1 + self._mode(args[0])) / 2
        return e.func(*args) if args else e


def _block(name_values, indent="    ") -> str:
    """C statements assigning each (target, expression) with shared subexpressions."""
    if not name_values:
        return ""
    targets = [n for n, _ in name_values]
    exprs = [v for _, v in name_values]
    reps, reduced = se.cse(exprs)
    lines = [f"{indent}const double {se.ccode(s)} = {se.ccode(v)};" for s, v in reps]
    lines += [f"{indent}{tgt} = {se.ccode(v)};" for tgt, v in zip(targets, reduced)]
    return "\n".join(lines)


def generate(model, events=(), signals=None) -> ModelCode:
    """C source for ``model`` (a StateSpace) with user ``events`` and input ``signals``.

    ``signals`` maps each input index to a Signal; numbers go into the run-time array sp.
    """
    table = model.table
    ev_exprs = [table.to_backend(ev.expression, f"event {ev.label}") for ev in events]
    resets = [
        [(model._state_index(k, f"the reset of event {ev.label}"),
          table.to_backend(v, f"the reset of event {ev.label}"))
         for k, v in (ev.reset or {}).items()]
        for ev in events
    ]
    parameters = _parameters(model, ev_exprs + [v for r in resets for _, v in r])
    pr = _Printer(model, parameters)
    nx, nu = len(model._x), len(model._u)
    E = [[compact(pr.c(e)) for e in row] for row in model._E]
    phi = [compact(pr.with_modes(pr.c(p))) for p in model._phi]
    # unit rows: E row i = e_i and column i zero elsewhere; the rest form the block E_BB
    unit = [
        i for i in range(nx)
        if all((E[i][j] == (1 if i == j else 0)) for j in range(nx))
        and all(E[r][i] == 0 for r in range(nx) if r != i)
    ]
    B = [i for i in range(nx) if i not in unit]
    pr.check_symbols(phi + [E[i][j] for i in B for j in B], "the model")
    X = [se.Symbol(f"x[{i}]") for i in range(nx)]
    F = [se.Symbol(f"f[{i}]") for i in range(nx)]
    R = []
    for i in range(nx):
        for k in range(nx):
            r = diff(phi[i], X[k])
            if i in B:
                for j in B:
                    dE = diff(E[i][j], X[k])
                    if dE != 0:
                        r -= dE * F[j]
            R.append((f"J[{i * nx + k}]", compact(r)))
    outputs = [pr.c(g) for g in model._g.values()]
    user_events = [pr.c(e) for e in ev_exprs]
    pr.check_symbols(outputs, "an output")
    pr.check_symbols(user_events, "an event")
    ng, nev, ny = len(pr.surfaces), len(user_events), len(outputs)
    surfaces = [se.sympify(s) for s in pr.surfaces]
    src = [
        "/* generated by dynsim: one model, its events and input signals */",
        _PRELUDE,
        f"#define NX {nx}\n#define NU {nu}\n#define NP {len(parameters)}\n#define NY {ny}",
        f"#define NG {ng}\n#define NEV {nev}\n#define NB {len(B)}",
        f"static const int BIDX[{max(len(B), 1)}] = {{{', '.join(map(str, B)) or '0'}}};",
        _read("csrc/tableaux.h"),
        "static void model_phi(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *phi, double *Eb) {",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)Eb;",
        _block([(f"phi[{i}]", phi[i]) for i in range(nx)]
               + [(f"Eb[{a * len(B) + b}]", E[i][j]) for a, i in enumerate(B)
                  for b, j in enumerate(B)]),
        "}",
        _JRHS_SIGNATURE + ";  /* in the Jacobian's own translation unit */",
        "static void model_outputs(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *y) {",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)y;",
        _block([(f"y[{k}]", g) for k, g in enumerate(outputs)]),
        "}",
        "static void model_events(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *g) {",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)g;",
        _block([(f"g[{k}]", s) for k, s in enumerate(surfaces)]
               + [(f"g[{ng + k}]", e) for k, e in enumerate(user_events)]),
        "}",
        _reset_code(pr, events, resets),
        _inputs_code(signals or {}, nu),
    ]
    text = "\n".join(src) + "\n" + _read("csrc/solvers.c")
    # The Jacobian is only needed by Radau, seldom evaluated, and the largest function by
    # far: in a unit of its own it compiles in parallel, and with less optimization when big.
    jac = "\n".join([_PRELUDE, _JRHS_SIGNATURE + " {",
                     "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)f;", _block(R), "}"])
    return ModelCode(text, jac, nx, nu, len(parameters), ny, ng, nev, parameters,
                     surfaces=[str(s) for s in surfaces])


def _parameters(model, extra_exprs) -> list:
    """The model's parameters and those that only events or resets use, sorted by name."""
    found = {p.name: p for p in model.parameters}
    states = {str(x) for x in model._x} | {str(u) for u in model._u}
    for e in extra_exprs:
        for s in e.free_symbols:
            user = model.table.user_of(s)
            if (isinstance(user, sp.Symbol) and str(s) not in states and user != t
                    and not isinstance(user, Input | Multiplier)):
                found.setdefault(user.name, user)
    return [found[k] for k in sorted(found)]


def _read(name: str) -> str:
    return resources.files("dynsim.numeric").joinpath(name).read_text()


def _reset_code(pr: _Printer, events, resets) -> str:
    lines = ["static void model_reset(int k, double t, double *x, const double *u,"
             " const double *p, const double *m) {",
             "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)k;"]
    for k, (ev, pairs) in enumerate(zip(events, resets)):
        if not pairs:
            continue
        pairs = [(i, pr.c(v)) for i, v in pairs]
        pr.check_symbols([v for _, v in pairs], f"the reset of event {ev.label}")
        lines.append(f"    if (k == {k}) {{")
        lines.append("        double xn[NX];")
        lines.append("        for (int i = 0; i < NX; i++) xn[i] = x[i];")
        lines.append(_block([(f"xn[{i}]", e) for i, e in pairs], indent="        "))
        lines.append("        for (int i = 0; i < NX; i++) x[i] = xn[i];")
        lines.append("    }")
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
        if isinstance(sig, _Callable):
            lines.append(f"    u[{j}] = cb({j}, t);")
        elif isinstance(sig, Signal):
            lines.append(f"    u[{j}] = {sig._c(params)};")
        else:
            lines.append(f"    u[{j}] = 0.0;")
    lines.append("}")
    return "\n".join(lines)


def signal_parameters(signals: dict, nu: int) -> np.ndarray:
    """The run-time numbers of the signals, in the layout ``_inputs_code`` printed."""
    params: list[float] = []
    for j in range(nu):
        sig = signals.get(j)
        if isinstance(sig, Signal) and not isinstance(sig, _Callable):
            sig._c(params)
    return np.asarray(params if params else [0.0], dtype=float)


def signal_structure(signals: dict, nu: int) -> str:
    return ";".join(signals[j]._structure() if j in signals else "0" for j in range(nu))

"""Generate the C source of one model: right-hand side, Jacobian, outputs, events, inputs.

The model E(x) x' = phi(x, u, t) is printed with common subexpressions shared (SymEngine's
cse) and joined to the integrators of ``csrc/solvers.c`` in one translation unit, so the
compiler inlines the model into the whole integration loop.

Non-smooth functions of the dynamics become held modes on switching surfaces (see
``modes.py``); expressions are printed as C statements by ``statements.py``, the Newton
matrices' structure is ``structure.py``'s and the inputs' code ``inputs.py``'s.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import symengine as se
import sympy as sp

from ..contract.model import contract_of
from ..core.algebra import compact, diff
from ..core.errors import ModelError
from ..core.symbols import Held, Input, Multiplier, t
from .abi import SurfaceKind, c_header, model_descriptor_source
from .inputs import _inputs_code
from .inputs import signal_parameters as signal_parameters
from .inputs import signal_structure as signal_structure
from .literals import _LITERAL
from .modes import _Printer
from .statements import _block, _ccode, _split_block, grouped
from .structure import _band_code, _triangular_blocks, _velocity_rows, newton_band
from .structure import _sparse_of as _sparse_of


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


#: equations longer than this (characters of C) are compiled in a unit of their own, in
#: parallel with the solvers and at -O1: gcc's time grows faster than linearly in a
#: function's size, and a small model keeps them inlined into the integrators
SPLIT_EQUATIONS = 60_000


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


@dataclass
class _MassMatrix:
    """The mass matrix E by rows: ``E[i]`` column -> entry, its nonzero entries only, and
    ``held[i]`` their columns (its structure). The unit rows (E row i = e_i and column i
    zero elsewhere) are ``unit``; the rest, ``B``, form the block E_BB (``position``: a
    row's index in it), ``diagonal`` or factored by its diagonal ``blocks``."""

    E: list[dict]
    held: list[list[int]]
    unit: list[int]
    B: list[int]
    diagonal: bool
    position: dict[int, int]
    blocks: list[int]


@dataclass
class _Printed:
    """A model's parts over the C names, ready to print: its equations and mass matrix, the
    Jacobian's entries (``R``: (target, entry)) and their ``pattern`` (row, state), the
    outputs and their rates, the user's events, the switching surfaces and their rates."""

    model: object
    pr: _Printer
    parameters: list
    events: list
    resets: list
    samples: list
    phi: list
    mass: _MassMatrix
    R: list
    pattern: list
    outputs: list
    output_rates: list
    user_events: list
    surfaces: list
    rates: list
    surf_u: bool
    watched: set
    jacobian: bool


def _generate(model, events, signals, jacobian: bool = True) -> ModelCode:
    ev_exprs, resets, held, samples, parameters = _backend_quantities(model, events)
    pr = _Printer(model, parameters)
    pr.held(model, held)
    nx, nu = len(model.x), len(model.u)
    known: dict = {}  # factor -> whether it is constant during a run (see grouped)
    E, rows = _mass_entries(pr, model, known)
    phi = _equations(pr, model, known)
    mass = _mass_matrix(pr, model, E, rows)
    pr.check_symbols(phi + [mass.E[i][j] for i in mass.B for j in mass.held[i]], "the model")
    X = [se.Symbol(f"x[{i}]") for i in range(nx)]
    F = [se.Symbol(f"f[{i}]") for i in range(nx)]
    R, pattern = _jacobian_entries(pr, model, phi, mass, known, X, F) if jacobian else ([], [])
    # outputs read the modes of the dynamics' surfaces (after the Jacobian: no new surface)
    outputs = [pr.ready(grouped(compact(pr.with_modes(pr.c(g), register=False)), known),
                        f"output {name}")
               for name, g in model.outputs.items()]
    output_rates = _output_rates(pr, model, known, X, F, nu)
    user_events = [pr.ready(pr.c(e), f"event {ev.label}") for e, ev in zip(ev_exprs, events)]
    pr.check_symbols(outputs, "an output")
    pr.check_symbols(user_events, "an event")
    surfaces = [pr.ready(se.sympify(s), "a switching surface of a non-smooth function")
                for s in pr.surfaces]
    pr.check_symbols(surfaces, "a switching surface of a non-smooth function")
    rates, surf_u, watched = _surface_rates(pr, surfaces, X, F, nu)
    p = _Printed(model, pr, parameters, list(events), resets, samples, phi, mass, R, pattern,
                 outputs, output_rates, user_events, surfaces, rates, surf_u, watched,
                 jacobian)
    src = _main_source(p, signals)
    text, equations_source = _joined(src, _equations_code(p), len(surfaces))
    jac = _jacobian_code(R, nx, len(surfaces)) if jacobian else ""
    U = [se.Symbol(f"u[{j}]") for j in range(nu)]
    ng = len(surfaces)
    return ModelCode(text, jac, nx, nu, len(parameters), len(outputs), ng, len(user_events),
                     parameters,
                     surfaces=[pr.show(s) for s in surfaces],
                     kinds=[SurfaceKind(pr.kinds.get(k, 0)) for k in range(ng)],
                     labels=[pr.labels.get(k, "") for k in range(ng)],
                     equations_source=equations_source,
                     watched_inputs=sorted(watched | {
                         j for e in user_events for j in range(nu)
                         if U[j] in se.sympify(e).free_symbols}))


def _backend_quantities(model, events):
    """In the table's backend: the events' functions, their resets, the quantities the
    simulator holds, the sampled updates, and the parameters (the model's and those that
    only these use)."""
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
    return ev_exprs, resets, held, samples, parameters


def _mass_entries(pr: _Printer, model, known: dict) -> tuple[list[dict], list[list[int]]]:
    """The mass matrix's nonzero entries by rows (column -> entry) and their columns.

    The mass matrix holds its non-smooth functions as modes too, on the same surfaces as
    phi: (2 + sign q) q'' = -q must switch at q = 0 exactly, not be integrated across it.
    """
    names = model.state_names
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
    return E, held


def _equations(pr: _Printer, model, known: dict) -> list:
    """The right-hand side phi, its non-smooth functions as modes, ready for C."""
    phi = []
    for i, p in enumerate(model.phi):
        what = f"the equation of {model.state_names[i]}'"
        p = pr.c(p)
        pr.check_piecewise(p.atoms(se.Piecewise), what)  # shown before modes replace it
        phi.append(pr.ready(grouped(compact(pr.with_modes(p)), known), what))
    return phi


def _mass_matrix(pr: _Printer, model, E: list[dict], held: list[list[int]]) -> _MassMatrix:
    """The unit rows and the block E_BB of the others, its entries ready for C."""
    nx, names = len(model.x), model.state_names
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
    diagonal = bool(B) and all(held[i] in ([i], []) for i in B)
    position = {j: b for b, j in enumerate(B)}
    blocks = [] if diagonal or len(B) <= 2 else _triangular_blocks(
        [[position[j] for j in held[i] if j in position] for i in B])
    return _MassMatrix(E, held, unit, B, diagonal, position, blocks)


def _jacobian_entries(pr: _Printer, model, phi, mass: _MassMatrix, known: dict, X, F):
    """The Jacobian's entries d/dx_k of phi_i - E_iB f_B as (target, entry), ready for C,
    and their (row, state) pattern.

    Only where x_k appears (the sparsity of the model: a chain's rows hold a few states
    each, so this is O(nonzeros), not O(nx^2 NB)).
    """
    nx, names, E, held = len(model.x), model.state_names, mass.E, mass.held
    index = {X[k]: k for k in range(nx)}

    def states_in(e) -> set[int]:
        return set() if isinstance(e, se.Number) else {
            index[v] for v in e.free_symbols if v in index}

    in_E = {i: [(j, states_in(E[i][j])) for j in held[i]] for i in mass.B}
    R, pattern = [], []
    for i in range(nx):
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
    return R, pattern


def _surface_rates(pr: _Printer, surfaces, X, F, nu: int):
    """dg/dt along the flow, d g_k/dx f + dg_k/dt + dg_k/du u', as (target, rate), whether
    any depends on the inputs, and the inputs they depend on.

    The simulator decides from these rates which side's law carries the state off a
    surface, and holds the state on it (Filippov sliding) when both push it back
    (csrc/solvers.c, slide_solve).
    """
    T, U = se.Symbol("t"), [se.Symbol(f"u[{j}]") for j in range(nu)]
    DU = [se.Symbol(f"du[{j}]") for j in range(nu)]
    rates, surf_u, watched = [], False, set()
    for k, g in enumerate(surfaces):
        r = diff(g, T)
        for i in range(len(X)):
            r += diff(g, X[i]) * F[i]
        for j in range(nu):
            dg = diff(g, U[j])
            if dg != 0:
                surf_u = True
                watched.add(j)
                r += dg * DU[j]
        rates.append((f"r[{k}]", pr.ready(compact(r), "the rate of a switching surface")))
    return rates, surf_u, watched


def _main_source(p: _Printed, signals) -> list[str]:
    """The lines of the model's main translation unit (the solvers follow), the equations'
    place held by "@EQUATIONS@"."""
    return [
        "/* generated by dynsim: one model, its events and input signals */",
        _PRELUDE,
        *_structure_code(p),
        _read("csrc/tableaux.h"),
        "@EQUATIONS@",
        _JRHS_SIGNATURE + ";  /* in the Jacobian's own translation unit */"
        if p.jacobian else "",
        *_events_code(p),
        *_surfaces_code(p),
        _reset_code(p.pr, p.events, p.resets),
        _sample_code(p.pr, p.samples, p.model.sample_time),
        _inputs_code(signals or {}, len(p.model.u)),
    ]


def _structure_code(p: _Printed) -> list[str]:
    """The sizes, the mass block's structure and the Newton matrices'."""
    mass, nx = p.mass, len(p.model.x)
    B, blocks = mass.B, mass.blocks
    return [
        f"#define NX {nx}\n#define NU {len(p.model.u)}\n#define NP {len(p.parameters)}\n"
        f"#define NY {len(p.outputs)}",
        f"#define NG {len(p.surfaces)}\n#define NEV {len(p.user_events)}\n#define NB {len(B)}",
        # a diagonal mass block (masses on their own coordinates: a chain) is held as its
        # diagonal and solved by division, O(NB) rather than a dense LU's O(NB^3)
        f"#define EB_DIAGONAL {int(mass.diagonal)}",
        # a block lower triangular E_BB (a model with its sensitivities, an interconnection)
        # is factored by its diagonal blocks
        f"#define EB_NBLK {len(blocks) - 1 if len(blocks) > 2 else 1}",
        "__attribute__((unused))",
        f"static const int EBLK[{max(len(blocks), 1)}] = "
        f"{{{', '.join(map(str, blocks)) or '0'}}};",
        f"#define HAVE_JACOBIAN {int(p.jacobian)}  /* 0: forward differences (explicit methods)*/",
        _band_code(newton_band(nx, p.pattern, B, mass.held, mass.diagonal,
                               _velocity_rows(p.phi, mass.unit))
                   if p.jacobian else None),
        "#define MEM(k) (m[2 * NG + (k)])  /* a play operator's held output */",
        # unused when there is no mass-matrix block (NB = 0) or no event: not a warning
        "__attribute__((unused))",
        f"static const int BIDX[{max(len(B), 1)}] = {{{', '.join(map(str, B)) or '0'}}};",
    ]


def _events_code(p: _Printed) -> list[str]:
    """The switching surfaces' and the user's event functions, and which events also fire
    at the start (Event.at_start)."""
    ng, nev = len(p.surfaces), len(p.user_events)
    return [
        "__attribute__((unused))",
        "static void model_events(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *g) {",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)g;",
        _block([(f"g[{k}]", s) for k, s in enumerate(p.surfaces)]
               + [(f"g[{ng + k}]", e) for k, e in enumerate(p.user_events)],
               what="the events and switching surfaces"),
        "}",
        "__attribute__((unused))",  # events that also fire at the start (Event.at_start)
        f"static const int EV_START[{max(nev, 1)}] = "
        f"{{{', '.join(str(int(ev.at_start)) for ev in p.events) or '0'}}};",
        f"#define SURF_U {int(p.surf_u)}  /* the surfaces depend on the inputs */",
    ]


def _surfaces_code(p: _Printed) -> list[str]:
    """Per switching surface: its kind, nesting, link, constants, axis, initial mode, and
    the function of the surfaces' rates."""
    pr, surfaces, ng = p.pr, p.surfaces, len(p.surfaces)
    nested = {k for k, g in enumerate(surfaces) if pr.kinds.get(k, SurfaceKind.PLAIN) == 0
              and any(str(v).startswith("m[") for v in g.free_symbols)}
    X = [se.Symbol(f"x[{i}]") for i in range(len(p.model.x))]
    return [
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
        _block(p.rates, what="the rates of the switching surfaces"),
        "}",
    ]


def _equations_code(p: _Printed) -> str:
    """The functions of the equations and mass block, the outputs and the outputs' rates,
    their linkage ("{linkage}") and the end of their signatures ("{end}") left to fill."""
    mass, nx = p.mass, len(p.model.x)
    B, E, position = mass.B, mass.E, mass.position
    phi_helpers, phi_body = _split_block(
        "model_phi", "double t, const double *x, const double *u, const double *p, "
        "const double *m, double *phi, double *Eb", "t, x, u, p, m, phi, Eb",
        [(f"phi[{i}]", p.phi[i]) for i in range(nx)]
        + ([(f"Eb[{a}]", E[i].get(i, se.Integer(0))) for a, i in enumerate(B)]
           if mass.diagonal else
           [(f"Eb[{a * len(B) + position[j]}]", E[i][j]) for a, i in enumerate(B)
            for j in mass.held[i]]), "the model's equations")
    out_helpers, out_body = _split_block(
        "model_outputs", "double t, const double *x, const double *u, const double *p, "
        "const double *m, double *y", "t, x, u, p, m, y",
        [(f"y[{k}]", g) for k, g in enumerate(p.outputs)], "the outputs")
    rate_helpers, rate_body = _split_block(
        "model_orate", "double t, const double *x, const double *u, const double *du, "
        "const double *p, const double *m, const double *f, double *yr",
        "t, x, u, du, p, m, f, yr", [(f"yr[{k}]", r) for k, r in enumerate(p.output_rates)],
        "the rates of the outputs")
    return "\n".join([
        phi_helpers,
        "{linkage}void model_phi(double t, const double *x, const double *u, const double *p,"
        " const double *m, double *phi, double *Eb){end}",
        "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)Eb;",
        f"    for (int z = 0; z < {len(B) * len(B)}; z++) Eb[z] = 0.0;"
        if B and not mass.diagonal else "",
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


def _joined(src: list[str], equations: str, ng: int) -> tuple[str, str]:
    """The main unit's text, with the solvers and the ABI, and the equations' own unit
    ("" when they are small enough to stay in the main one, where the solvers inline
    them)."""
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
    return ("\n".join(src) + "\n" + c_header() + _read("csrc/solvers.c")
            + model_descriptor_source() + _ABI, equations_source)


def model_unit(source: str) -> str:
    """The model's own functions and descriptor, without the integrators: ``source`` (a
    model's whole unit, from generate) with csrc/solvers.c cut out, for the shared runtime
    (build.runtime) to run."""
    solvers, tables = _read("csrc/solvers.c"), _read("csrc/tableaux.h")
    if solvers not in source or tables not in source:
        raise ValueError("not a model unit printed by codegen.generate")
    # (the methods' tableaux are the runtime's: runtime_source)
    return source.replace(solvers, "", 1).replace(tables, "", 1)


def runtime_source() -> str:
    """The C source of the shared runtime: every integrator of ``csrc/solvers.c`` built once
    (build.runtime), reading each model's sizes, tables and functions from its descriptor
    (``DynModel``) instead of constants; its entry points take the descriptor first."""
    return "\n".join([
        "/* generated by dynsim: the shared runtime of every model's integrators */",
        "#define DYNSIM_RUNTIME 1",
        f"#define NW {MODE_WORD}  /* numbers per surface in a mode word */",
        "#include <math.h>", "#include <stddef.h>",
        c_header(), _read("csrc/tableaux.h"), _read("csrc/solvers.c"), _RUNTIME_ABI])


def _jacobian_code(R, nx: int, ng: int) -> str:
    """The Jacobian's own unit.

    The Jacobian is only needed by Radau, seldom evaluated, and the largest function by
    far: in a unit of its own it compiles in parallel, and with less optimization when big.
    """
    jac_helpers, jac_body = _split_block(
        "model_jrhs", "double t, const double *x, const double *u, const double *p, "
        "const double *m, const double *f, double *J", "t, x, u, p, m, f, J", R,
        "the Jacobian")
    return "\n".join([_PRELUDE, f"#define NG {ng}",
                      "#define MEM(k) (m[2 * NG + (k)])  /* a held value (play, floor) */",
                      JACOBIAN_FUNCTION, jac_helpers, _JRHS_SIGNATURE + " {",
                      "    (void)t; (void)x; (void)u; (void)p; (void)m; (void)f;",
                      f"    for (int z = 0; z < {nx * nx}; z++) J[z] = 0.0;",
                      jac_body, "}"])


#: Where the Jacobian's unit ends its prelude and its functions begin (jacobian_function).
JACOBIAN_FUNCTION = "/* the Jacobian's functions */"


def jacobian_function(jacobian_source: str) -> str:
    """The Jacobian's functions alone, without its unit's prelude: for a model unit that
    holds them itself (library.load_model: one compile instead of two and a link)."""
    return jacobian_source.split(JACOBIAN_FUNCTION, 1)[1] if jacobian_source else ""


def _output_rates(pr: _Printer, model, known: dict, X, F, nu: int) -> list:
    """dy_k/dt along the flow, dh_k/dx f + dh_k/dt + dh_k/du u' for each output y_k = h_k
    (with the modes the run holds, constant between switches): an extremum of an output is
    a root of its rate, which the run's states give as exactly as its values (the
    derivative of the value's interpolant is an order less exact; numeric/dense.py). An
    output whose rate C cannot evaluate (a kink of the output alone, a function SymPy
    cannot differentiate) gets NaN, and its extrema fall back to its interpolant's."""
    T, U = se.Symbol("t"), [se.Symbol(f"u[{j}]") for j in range(nu)]
    DU = [se.Symbol(f"du[{j}]") for j in range(nu)]
    state_of = {x: i for i, x in enumerate(X)}
    input_of = {u: j for j, u in enumerate(U)}
    out = []
    for name, g in model.outputs.items():
        try:
            h = pr.with_modes(pr.c(g), register=False)
            r = diff(h, T)
            # only the states and inputs h holds (a derivative by any other is 0): O(terms)
            # per output, not O(states); a chain's 2N outputs cost O(N), not O(N^2)
            held = h.free_symbols
            for x in sorted((x for x in held if x in state_of), key=state_of.get):
                r += diff(h, x) * F[state_of[x]]
            for u in sorted((u for u in held if u in input_of), key=input_of.get):
                r += diff(h, u) * DU[input_of[u]]
            out.append(pr.ready(grouped(compact(r), known), f"the rate of output {name}"))
        except (ModelError, RuntimeError, TypeError, ValueError, NotImplementedError):
            out.append(_NO_RATE)
    return out


_NO_RATE = se.Symbol("NAN")  # (math.h's quiet NaN)


#: From this many states on, an explicit method's library is built without the analytic
#: Jacobian (simulate._prepared); below, one library with it serves every method.
LAZY_JACOBIAN_STATES = 32


# After solvers.c, so that sizeof(Run) is the one the integrators use. build.load compares
# these with what Python expects before running anything: a library of another model, or
# one built against another Run layout, is rebuilt instead of executed. DYNSIM_KEY is the
# cache key, given to the compiler with -D (the source cannot contain its own hash).
# dynsim_abi writes at most 64 longs (build.py's buffer), out[0] always the version.
ABI_VERSION = 8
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


_RUNTIME_ABI = f"""
#ifndef DYNSIM_KEY
#define DYNSIM_KEY ""
#endif
const char *dynsim_key(void) {{ return DYNSIM_KEY; }}
void dynsim_abi(long *out) {{  /* no model's shape: -1 (build.py compares these) */
    out[0] = {ABI_VERSION}; for (int i = 1; i < 7; i++) out[i] = -1;
    out[7] = (long) sizeof(Run);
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



"""The descriptor form E x' = phi of unconstrained equations of motion M(q) q'' = F.

A coordinate with inertia gives two states (q, q') with q' = v and the rows of M; one
without inertia whose velocity its equation holds (a damper: c q' = ...) is a first-order
state; one whose equation holds no rate at all (a massless lever between springs) is solved
algebraically and substituted. The rows of E are the derivatives of M q'' - F by the rates,
so M is never inverted symbolically.
"""

from __future__ import annotations

from ..core.algebra import SymbolTable, display_name
from ..core.errors import ModelError
from ..core.random_checks import inertial_coordinates
from ..core.sparse import SparseRows, nonzero
from ..core.symbols import t


def descriptor_of(table: SymbolTable, coords, M, F) -> tuple:
    """(state atoms, state symbols, their rates, E, phi, the algebraic solutions) of
    M q'' = F over ``coords`` in ``table`` (backend rows M and forcing F): states x = (q, q'),
    E = diag(I, M), phi = (q', F), with the coordinates of neither inertia nor damping
    solved for and the rest of first order (see the module docstring)."""
    n = len(coords)
    v, a = table.v, table.a
    inertial = inertial_coordinates(M)
    G = [sum((e * a[j] for j, e in M[i].items()), table.sympify(0)) - F[i]
         for i in range(n)]
    first_order, algebraic = _without_inertia(G, inertial, v, n)
    w = [v[j] for j in first_order] + [a[j] for j in inertial]
    w_coord = first_order + inertial
    Ew = _rate_rows(table, M, F, G, w, inertial)
    _refuse_nonlinear_rates(Ew, set(w), coords, w_coord, len(first_order))
    rows_w = [i for i in range(n) if Ew[i]]
    in_w = set(rows_w)
    rows_alg = [i for i in range(n) if i not in in_w]
    if len(rows_w) != len(w) or len(rows_alg) != len(algebraic):
        _refuse_undetermined(coords, rows_w, rows_alg, w_coord, inertial, algebraic)
    solved = _solve_algebraic(table, coords, G, rows_alg, algebraic)
    if solved:
        G = [g.subs(solved) for g in G]
        Ew = [{k: d for k, e in row.items() if nonzero(d := e.subs(solved))}
              for row in Ew]
    return (*_state_form(table, coords, G, Ew, w, rows_w, inertial, algebraic), solved)


def _without_inertia(G, inertial, v, n) -> tuple[list, list]:
    """(first-order, algebraic) coordinates among those without inertia: first order when
    some equation holds its velocity, algebraic when none does."""
    has_inertia = set(inertial)
    others = [j for j in range(n) if j not in has_inertia]
    in_G = set().union(*(g.free_symbols for g in G))
    first_order = [j for j in others if v[j] in in_G]
    algebraic = [j for j in others if j not in first_order]
    return first_order, algebraic


def _rate_rows(table: SymbolTable, M, F, G, w, inertial) -> list[dict]:
    """Row i: rate index k -> d G_i / d w_k, where not zero."""
    a = table.a
    # one traversal per equation and per nonzero entry (each holds few rates: sparse)
    w_set = set(w)
    Ew = []
    w_index = {wk: k for k, wk in enumerate(w)}
    acc, coord_of = set(a), {a[j]: j for j in inertial}
    for i, g in enumerate(G):
        row = {}
        # where F_i holds no acceleration, dG_i/da_j is M_ij itself (G = M a - F): no
        # differentiation of the whole equation per acceleration (the n-link pendulum's
        # equations hold O(n^2) terms each)
        known = not (F[i].free_symbols & acc)
        for wk in g.free_symbols & w_set:
            d = M[i][coord_of[wk]] if known and wk in coord_of else table.diff(g, wk)
            if nonzero(d):
                row[w_index[wk]] = d
        Ew.append(row)
    return Ew


def _refuse_nonlinear_rates(Ew, w_set, coords, w_coord, n_first_order: int) -> None:
    """Refuse an equation whose derivative by a rate still holds a rate."""
    for i, row in enumerate(Ew):
        for k, e in sorted(row.items()):
            if e.free_symbols & w_set:
                kind = "acceleration" if k >= n_first_order else "velocity"
                raise ModelError(
                    f"the equation of {display_name(coords[i])} is not linear in the "
                    f"{kind} of {display_name(coords[w_coord[k]])} (for example Coulomb "
                    "friction on a massless part); give the part a mass or a viscous "
                    "path so the rates are determined"
                )


def _refuse_undetermined(coords, rows_w, rows_alg, w_coord, inertial, algebraic) -> None:
    """The equations holding rates are not as many as the rates, or those holding none
    not as many as the coordinates of neither inertia nor damping."""
    rates_named = ", ".join(_rate_label(coords[j], j in inertial) for j in w_coord)
    fixed_named = ", ".join(display_name(coords[j]) for j in algebraic)
    raise ModelError(
        "the equations do not determine the motion: "
        f"{len(rows_w)} equation(s) hold rates for {len(w_coord)} unknown rate(s) "
        f"({rates_named or 'none'}) and {len(rows_alg)} hold none for "
        f"{len(algebraic)} coordinate(s) without inertia or damping "
        f"({fixed_named or 'none'})"
        "; check that every coordinate without mass is tied to the rest by a spring "
        "or a damper"
    )


def _state_form(table: SymbolTable, coords, G, Ew, w, rows_w, inertial, algebraic) -> tuple:
    """(state atoms, state symbols, rates, E, phi): the positions (in coordinate order),
    then the velocities of the inertial coordinates; q_j' = v_j, then one row per
    equation holding rates."""
    x, v, a = table.x, table.v, table.a
    n = len(coords)
    w_set = set(w)
    fixed = set(algebraic)
    pos = [j for j in range(n) if j not in fixed]
    pos_of = {j: k for k, j in enumerate(pos)}
    state_atoms = [coords[j] for j in pos] + [coords[j].diff(t) for j in inertial]
    xs = [x[j] for j in pos] + [v[j] for j in inertial]
    rates = [v[j] for j in pos] + [a[j] for j in inertial]
    col_of = {str(r): k for k, r in enumerate(rates)}
    nx = len(xs)
    zero, one = table.sympify(0), table.sympify(1)
    rows, phi = [], []
    for j in inertial:  # q_j' = v_j
        rows.append({pos_of[j]: one})
        phi.append(v[j])
    for i in rows_w:
        rows.append({col_of[str(w[k])]: e for k, e in Ew[i].items()})
        # the rates G_i holds set to zero (a substitution of all of them per row would
        # convert the whole map each time: O(n^2))
        phi.append(-G[i].subs({wk: 0 for wk in G[i].free_symbols & w_set}))
    if nx == 0:
        raise ModelError("the model has no states: every coordinate is fixed by the others")
    return state_atoms, xs, rates, SparseRows(rows, nx, zero), phi


def _rate_label(q, inertial: bool) -> str:
    return display_name(q) + ("''" if inertial else "'")


def _solve_algebraic(table: SymbolTable, coords, G, rows, algebraic) -> dict:
    """Solve the equations without rates for the coordinates without inertia or damping."""
    if not algebraic:
        return {}
    names = ", ".join(display_name(coords[j]) for j in algebraic)
    unknowns = [table.x[j] for j in algebraic]
    try:
        sols = table.solve([G[i] for i in rows], unknowns)
    except NotImplementedError:
        sols = []
    if len(sols) != 1 or len(sols[0]) != len(unknowns):
        raise ModelError(
            f"coordinate(s) {names} have neither inertia nor damping, so their equations "
            f"must fix them algebraically, but they have {len(sols)} solution(s) there; "
            "give them a small mass or damping, or eliminate them by hand"
        )
    return sols[0]

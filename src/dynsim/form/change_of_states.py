"""A change of states z = h(x) (StateSpace.in_states): the rates z' = (dh/dx) x'(x) with
x' solved from E x' = phi; m pivot states x_p with dh/dx_p nonsingular (chosen at a random
point) are solved for, x_p = X(z, w), and substituted, after which the rest w must drop
out exactly, from the rates, the outputs and the model's own events alike.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import sympy as sp

from ..contract.model import state_name
from ..core.errors import ModelError
from ..core.identity import identically_zero
from ..core.printing import text
from ..core.random_checks import RANDOM_TRIES, evaluate, inconclusive
from ..core.symbols import t


def change_states(E: sp.Matrix, phi: sp.Matrix, atoms, state_names, inputs, spec: list,
                  drop_dependent: bool, resolve, outputs, events) -> tuple | None:
    """(f, the new states, outputs, events) in the new states ``spec`` ((name, expression)
    pairs) of the model E x' = phi over the states ``atoms``, or None where every
    candidate is fixed (the model then has no states). ``resolve(name, expression)`` is a
    candidate as the model reads an output (in the atoms); ``outputs`` (name -> expression
    in the atoms) are the declared outputs, or None; ``events`` the model's own."""
    X = [sp.Dummy(f"_x{k}", real=True) for k in range(len(atoms))]
    to_X = dict(zip(atoms, X, strict=True))
    rates = _solved_rates(E.xreplace(to_X), phi.xreplace(to_X), state_names, spec)
    names, H = _candidates(spec, resolve, to_X, X, state_names, inputs, drop_dependent)
    given = dict(spec)  # (a candidate skipped as fixed shifts the positions: by name)
    if not H:
        return None
    symbols = set().union(*(h.free_symbols for h in H), *(r.free_symbols for r in rates))
    index = {x: k for k, x in enumerate(X)}
    J = _jacobian(H, index)
    Jn = _numeric_jacobian(J, symbols)
    tol = 1e-9
    keep = _independent(Jn, tol, names, drop_dependent)
    names, H = [names[k] for k in keep], [H[k] for k in keep]
    J = J.extract(keep, list(range(len(X))))
    p_idx = _pivot_columns(Jn[keep], tol)
    w_idx = [j for j in range(len(X)) if j not in p_idx]
    Z = _new_state_symbols(names, [(n, given[n]) for n in names], atoms)
    Zd = [sp.Dummy(f"_z{k}", real=True) for k in range(len(Z))]
    sol = _pivot_solution(H, J, X, p_idx, Zd, names, atoms)
    rewrite = _InNewStates(sol, [X[j] for j in w_idx], symbols | set(Zd), atoms, X, names)
    back = dict(zip(Zd, Z, strict=True))
    f = []
    for name, h in zip(names, H, strict=True):
        # the chain rule over the states h holds only (O(n) per state, not O(n^2))
        rate = sum((sp.diff(h, x) * rates[index[x]] for x in sorted(
            h.free_symbols & set(index), key=index.get)), sp.S.Zero)
        rate += sp.diff(h, t)  # X are independent of t: this is the explicit dependence
        f.append(rewrite(rate, f"the rate of {name}").xreplace(back))
    if outputs is not None:
        outputs = {name: rewrite(e.xreplace(to_X), f"output {name}").xreplace(back)
                   for name, e in outputs.items()}
    return f, Z, outputs, _new_events(events, atoms, state_names, X, to_X, Z, H, rewrite,
                                     back)


def _solved_rates(E: sp.Matrix, phi: sp.Matrix, state_names, spec) -> sp.Matrix:
    """x' from E x' = phi, symbolically (each row alone where E is diagonal)."""
    if all(E[i, j] == 0 for i, j in E.todok() if i != j):  # diagonal (unit rows, masses)
        return sp.Matrix([phi[i] / E[i, i] for i in range(E.rows)])
    try:
        return E.LUsolve(phi)
    except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError) as exc:
        raise ModelError(
            f"the rates of the states ({', '.join(state_names)}) cannot be solved "
            f"symbolically from E x' = phi ({exc}), so the states "
            f"{', '.join(name for name, _ in spec)} cannot be given") from exc


def _candidates(spec, resolve, to_X, X, state_names, inputs, drop_dependent) -> tuple:
    """(names, h(x)) of the new states given, each a function of the states (in X) that
    holds no input; one fixed whatever the states is skipped with ``drop_dependent``."""
    names, H = [], []
    for name, expr in spec:
        e = resolve(name, expr).xreplace(to_X)
        left = [a for a in e.atoms(sp.Derivative, sp.core.function.AppliedUndef)]
        if left:
            raise ModelError(f"state {name} = {expr} is not a function of the model's states "
                             f"({', '.join(state_names)}): it holds {left[0]}")
        if not e.free_symbols & set(X):
            if drop_dependent:  # fixed in this circuit (an inductor an open switch cuts)
                continue
            raise ModelError(
                f"{name} = {text(e)} whatever the states: it is fixed by the inputs and "
                "parameters, so it is no state (a capacitor across a voltage source, or an "
                "inductor in series with a current source?); leave it out of states=")
        if any(u in e.free_symbols for u in inputs):
            raise ModelError(f"state {name} = {text(e)} depends on an input, so its rate "
                             "would need the input's derivative; give states of the model only")
        names.append(name)
        H.append(e)
    return names, H


def _jacobian(H, index) -> sp.Matrix:
    """dh/dx, differentiated only where a state appears."""
    J = sp.zeros(len(H), len(index))
    for r, h in enumerate(H):
        for x in h.free_symbols:
            if x in index:
                J[r, index[x]] = sp.diff(h, x)
    return J


def _independent(Jn: np.ndarray, tol: float, names, drop_dependent: bool) -> list[int]:
    """The candidates (rows of dh/dx, in their order) that raise the rank; one that does
    not is refused by name unless ``drop_dependent``."""
    keep = _greedy_independent(Jn, tol)
    if not drop_dependent and len(keep) < len(names):
        k = next(k for k in range(len(names)) if k not in keep)
        before = ", ".join(names[j] for j in keep if j < k) or "the parameters"
        raise ModelError(f"state {names[k]} depends on {before}: the states must be "
                         "independent; leave it out")
    return keep


def _numeric_jacobian(J: sp.Matrix, symbols) -> np.ndarray:
    """dh/dx at the first random point where its nonzero entries evaluate."""
    held = [(r, c, e) for (r, c), e in J.todok().items()]  # the nonzero entries
    for seed in range(RANDOM_TRIES):
        values = _sample([e for _, _, e in held], symbols, seed)
        if values is not None:
            Jn = np.zeros(J.shape)
            for (r, c, _), value in zip(held, values, strict=True):
                Jn[r, c] = value
            return Jn
    raise inconclusive("that the states given are independent", RANDOM_TRIES)


def _new_state_symbols(names, spec, atoms) -> list:
    """The new states as the model will hold them: a state of the model kept under its own
    name is itself, any other a real symbol of its name."""
    Z = []
    for name, (_, expr) in zip(names, spec, strict=True):
        e = sp.sympify(expr)
        Z.append(e if e in atoms and state_name(e) == name else sp.Symbol(name, real=True))
    return Z


def _pivot_solution(H, J, X, p_idx, Zd, names, atoms) -> dict:
    """x_p = X(z, w) from z = h(x) for the pivot states (linearly where h is linear in
    them, else by SymPy's solve), checked to reproduce z = h exactly."""
    Xp = [X[j] for j in p_idx]
    pivots = set(Xp)
    linear = all(sp.diff(h, a, b) == 0 for h in H
                 for a in h.free_symbols & pivots for b in h.free_symbols & pivots)
    solving = (f"the states {', '.join(names)} cannot be solved for the model's states "
               f"({', '.join(state_name(atoms[j]) for j in p_idx)})")
    if len(p_idx) < len(H):  # independent rows always find as many columns; kept as a guard
        raise ModelError(f"{solving}: no {len(H)} of them make dh/dx nonsingular; give "
                         "independent states")
    equations = [z - h for z, h in zip(Zd, H, strict=True)]
    sol = _linear_solution(H, J, Xp, p_idx, Zd, equations) if linear else None
    if sol is not None:
        return sol
    try:
        sols = sp.solve(equations, Xp, dict=True)
    except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError) as exc:
        raise ModelError(f"{solving}: SymPy could not solve them ({exc}); give states "
                         "that are solvable for them") from exc
    if len(sols) != 1:
        raise ModelError(f"the states {', '.join(names)} cannot be solved uniquely for the "
                         f"model's states ({len(sols)} solutions); give states that are")
    sol = sols[0]
    if set(sol) != set(Xp) or not _solves(equations, sol):
        raise ModelError(f"{solving}: the solution found does not reproduce them; give "
                         "states that are solvable for them")
    return sol


def _linear_solution(H, J, Xp, p_idx, Zd, equations) -> dict | None:
    """x_p from the linear system (dh/dx_p) x_p = z - h(x_p = 0), or None where SymPy
    cannot decide a pivot or the result does not reproduce z = h."""
    A = J.extract(list(range(len(H))), p_idx)
    b = sp.Matrix([z - h.xreplace({x: 0 for x in Xp}) for z, h in zip(Zd, H, strict=True)])
    try:
        if all(A[i, j] == 0 for i, j in A.todok() if i != j):  # diagonal: each alone
            solved = [b[i] / A[i, i] for i in range(len(Xp))]
        else:
            solved = list(A.LUsolve(b))
        sol = dict(zip(Xp, [sp.cancel(e) for e in solved], strict=True))
    except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError):
        return None  # a pivot SymPy could not decide: the general solve
    return sol if _solves(equations, sol) else None


class _InNewStates:
    """An expression of the old states in the new: x_p = X(z, w) substituted, after which
    it must not depend on the free states w (checked exactly, and numerically where the
    derivative does not simplify), which are then set to 0 (1 where 0 is singular)."""

    def __init__(self, sol, free, seen_symbols, atoms, X, names):
        self.sol, self.free, self.seen_symbols = sol, free, seen_symbols
        self.atoms, self.X, self.names = atoms, X, names

    def __call__(self, e, what):
        free = self.free
        e = sp.cancel(sp.together(e.xreplace(self.sol)))
        held = e.free_symbols
        if not any(w in held for w in free):
            return e  # (already cancelled: nothing to set to 0)
        for w in free:
            if w not in held:
                continue
            d = sp.diff(e, w)
            if identically_zero(d):
                continue
            self._refuse(w, d, what)
        zero = e.xreplace({w: 0 for w in free})
        if zero.has(sp.zoo, sp.nan, sp.oo):
            zero = e.xreplace({w: 1 for w in free})
        return sp.cancel(zero) if not zero.has(sp.Piecewise) else zero

    def _refuse(self, w, d, what):
        """``what`` depends on the free state w (d its derivative by w, not simplified
        to 0): refused by name where it is nonzero at a random point, else inconclusive."""
        vals = None
        for seed in range(RANDOM_TRIES):
            vals = _sample([d], self.seen_symbols | set(self.free), seed)
            if vals is not None:
                break
        named = state_name(self.atoms[self.X.index(w)])
        if vals is None or abs(vals[0]) > 1e-9:
            raise ModelError(
                f"{what} depends on {named}, which is not among the states "
                f"({', '.join(self.names)}): they do not determine their own motion; add "
                f"{named} (or what it stands for) to states=")
        raise inconclusive(f"that {what} does not depend on {named}", RANDOM_TRIES)


def _new_events(events, atoms, state_names, X, to_X, Z, H, rewrite, back) -> list:
    """The model's own events in the new states: z+ = h(x+), each new state at the reset's
    values of the old."""
    out = []
    for ev in events:
        what = f"the model's own event {ev.label}"
        after = {}
        for key, value in (ev.reset or {}).items():
            k = atoms.index(key) if key in atoms else state_names.index(str(key))
            after[X[k]] = sp.sympify(value).xreplace(to_X)
        reset = {z: rewrite(h.xreplace(after), f"the reset of {what}").xreplace(back)
                 for z, h in zip(Z, H, strict=True) if h.free_symbols & set(after)}
        out.append(dataclasses.replace(
            ev, expression=rewrite(ev.expression.xreplace(to_X), what).xreplace(back),
            reset=reset or None))
    return out


def _sample(exprs, symbols, seed: int) -> np.ndarray | None:
    """Floats of SymPy expressions at a random point of their symbols (states, the
    ``_x`` Dummies, of either sign), or None where they do not evaluate there
    (random_checks.evaluate decides)."""
    rng = np.random.default_rng(1000 + seed)
    point = {x: sp.Float(rng.uniform(0.5, 2.0) * rng.choice([-1, 1]) if x.name.startswith(
        "_x") else rng.uniform(0.5, 2.0)) for x in symbols}
    return evaluate([sp.sympify(e) for e in exprs], point)


def _greedy_independent(rows: np.ndarray, tol: float, stop: int | None = None) -> list[int]:
    """The indices of the rows that raise the rank, scanned in order: each row's distance
    to the span of those taken before (Gram-Schmidt, orthogonalized twice) exceeds
    ``tol`` times its own length. Scaling a row (a state in other units: an inductor
    current has entries 1/L, a capacitor voltage 1) changes neither the rank nor the
    decision. O(rank x size) instead of a rank decomposition per row; ``stop``: at most
    that many."""
    basis = np.zeros((0, rows.shape[1]))
    taken: list[int] = []
    for k, row in enumerate(rows):
        r = np.array(row, dtype=float)
        length = float(np.linalg.norm(r))
        if length == 0.0:
            continue
        r /= length
        for _ in range(2):
            r -= basis.T @ (basis @ r)
        size = float(np.linalg.norm(r))
        if size > tol:
            basis = np.vstack([basis, r / size])
            taken.append(k)
            if stop is not None and len(taken) == stop:
                break
    return taken


def _pivot_columns(rows: np.ndarray, tol: float) -> list[int]:
    """For independent rows (m of them), m columns making a nonsingular block, preferring
    earlier columns: those taken while they raise the rank (greedy pivoting), after
    scaling each row to unit length. The scaling matters: a row in other units (1e9 x1
    beside x1 + x2) would otherwise shrink the others' share of every column until the
    columns looked parallel, and fewer than m were taken. Should the greedy scan still
    stop short (rows independent only just above ``tol``), the rest are completed by
    column pivoting (the column farthest from the span of those taken, each time)."""
    m = rows.shape[0]
    lengths = np.linalg.norm(rows, axis=1)
    scaled = rows / np.where(lengths > 0.0, lengths, 1.0)[:, None]
    taken = _greedy_independent(scaled.T, tol, stop=m)
    if len(taken) < m:
        basis = np.zeros((0, m))
        for j in taken:
            r = scaled[:, j].copy()
            for _ in range(2):
                r -= basis.T @ (basis @ r)
            basis = np.vstack([basis, r / np.linalg.norm(r)])
        while len(taken) < m:
            best, best_r, best_size = None, None, 0.0
            for j in range(scaled.shape[1]):
                if j in taken:
                    continue
                r = scaled[:, j].copy()
                for _ in range(2):
                    r -= basis.T @ (basis @ r)
                size = float(np.linalg.norm(r))
                if size > best_size:
                    best, best_r, best_size = j, r, size
            if best is None:
                break
            taken.append(best)
            basis = np.vstack([basis, best_r / best_size])
        taken.sort()
    return taken


def _solves(equations, sol) -> bool:
    """Whether ``sol`` makes every equation vanish exactly (the back-substitution
    x_p = X(z, w) must reproduce z = h(x), not approximately)."""
    for eq in equations:
        r = eq.xreplace(sol)
        if r.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            return False
        r = sp.cancel(sp.together(r))
        if r != 0 and sp.simplify(r) != 0:
            return False
    return True

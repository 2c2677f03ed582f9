"""The invariants of a model: holonomic constraints that the states must satisfy.

A model formed with ``constraints="multipliers"`` keeps every coordinate q as a state and
imposes only phi'' = 0 (or Baumgarte's phi'' + 2 alpha phi' + beta^2 phi = 0). Its states
are admissible only on the manifold

    h(x, t) = [phi(q, t); Phi(q, t) q' + phi_t(q, t)] = 0,

which the flow keeps (dh/dt = K h with K = [[0, I], [-beta^2, -2 alpha]]) but E x' = phi
alone does not impose: a state off it is a different (wrong) system (another rod length).
These helpers are what analysis and simulation use to hold a model to h = 0:

- a residual test with the rule of :func:`dynsim.analysis.equilibrium.residual_scale`'s
  first part: |h_k| <= tol * sum_j |t_kj| with h_k = sum_j t_kj (rounding, in the row's
  own units);
- the linearization on the manifold. At an equilibrium on h = 0, differentiating
  H f = K h (H = dh/dx) gives H A = K H, so A maps the tangent space ker H into itself:
  with T spanning ker H, A T = T A_red. The tangent space is parametrised by independent
  coordinates q_i (and q_i'), chosen where the constraint Jacobian of the dependent ones,
  Phi_d, is nonsingular (the implicit function theorem); T = [I; -H_d^{-1} H_i] in those
  terms, and A_red = (A T) restricted to the rows of the independent states. B lies in
  ker H (the inputs do not enter phi), so B_red is B's independent rows. The eigenvalues
  of A_red are those of the motion on the constraint; the rest of A's are K's (a Jordan
  block at 0 for Baumgarte (0, 0)), which belong to the constraint's drift, not to the
  system.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import sympy as sp

from ..core.algebra import terms_of
from ..core.errors import ModelError
from ..core.printing import text

__all__ = ["labels", "check_point", "numeric_residuals", "violation_message",
           "tangent_reduction"]

TOL = 1e-8  # the default relative tolerance of a state on the constraints


def labels(model) -> list[str]:
    """Each invariant in the user's terms, "X**2 + Y**2 - l**2 = 0"."""
    return [f"{text(model.table.to_sympy(h))} = 0" for h in model.invariants]


def _kind(model, k: int) -> str:
    half = len(model.invariants) // 2
    return "the constraint" if k < half else "the velocity form of the constraint"


def check_point(model, pt: dict, what: str, tol: float = TOL) -> None:
    """Refuse a point (backend symbol -> value, states, parameters and t) off an invariant:
    numerically when it evaluates to numbers, exactly otherwise (undecidable: refused)."""
    for k, h in enumerate(model.invariants):
        # the values of the symbols h holds only, and the invariant formatted only for an
        # error (str of a bicycle's constraint and its velocity form took minutes)
        own = {s: pt[s] for s in h.free_symbols if s in pt}
        v = h.subs(own)
        if v == 0:
            continue
        if not v.free_symbols:
            r = as_float(v)
            terms = terms_of(h)
            scale = sum(abs(as_float(a.subs(own))) for a in terms)
            if np.isfinite(r) and abs(r) <= tol * scale:
                continue
            shown = f"{r:.6g}"
        else:
            vs = sp.simplify(model.table.to_sympy(v))
            if vs == 0:
                continue
            shown = text(vs)
            if vs.is_zero is None:
                raise ModelError(
                    f"{what}: cannot decide whether the point satisfies {_kind(model, k)} "
                    f"{_label(model, k)} (it leaves {shown} there); give numeric params=..."
                )
        raise ModelError(
            f"{what}: the point is off {_kind(model, k)} {_label(model, k)}: it is {shown} "
            "there, not 0. The states of a model that keeps its constraints as invariants "
            "(formed with constraints='multipliers', or holonomic constraints reduced beside "
            "nonholonomic ones) must lie on them (positions and velocities): choose a point "
            "on them"
        )


def _label(model, k: int) -> str:
    return f"{text(model.table.to_sympy(model.invariants[k]))} = 0"


def numeric_residuals(model, parameters, x, p, t0):
    """(residuals, scales) of every invariant for states x (nx, or batch x nx) and the
    values p of the user's parameter symbols ``parameters`` (in that order): arrays of
    shape (batch, k)."""
    table = model.table
    cache = model.cache.setdefault("invariants", {})
    key = tuple(parameters)
    if key not in cache:
        users = [*model.states, *parameters,
                 table.to_sympy(table.time)]
        dummies = [sp.Dummy() for _ in users]
        rule = dict(zip(users, dummies, strict=True))

        def sym(e):
            return table.to_sympy(e).xreplace(rule)

        resid, scale = [], []
        for h in model.invariants:
            terms = terms_of(h)
            resid.append(sym(h))
            scale.append(sum((sp.Abs(sym(a)) for a in terms), sp.S.Zero))
        cache[key] = (sp.lambdify(dummies, resid, modules="numpy"),
                      sp.lambdify(dummies, scale, modules="numpy"))
    fr, fs = cache[key]
    x = np.atleast_2d(np.asarray(x, dtype=float))
    p = np.atleast_2d(np.asarray(p, dtype=float))[:, :len(parameters)]
    batch = max(x.shape[0], p.shape[0])
    x = np.broadcast_to(x, (batch, x.shape[1]))
    p = np.broadcast_to(p, (batch, p.shape[1]))
    cols = [x[:, i] for i in range(x.shape[1])] + [p[:, j] for j in range(p.shape[1])] \
        + [np.full(batch, float(t0))]
    r = np.stack([np.broadcast_to(v, (batch,)) for v in fr(*cols)], axis=1)
    s = np.stack([np.broadcast_to(v, (batch,)) for v in fs(*cols)], axis=1)
    return r, s


def violation_message(model, parameters, x, p, t0, tol: float) -> str:
    """"" when every member's state lies on the invariants, else a sentence naming the
    first invariant violated, its residual and (for a batch) the member."""
    if not model.invariants:
        return ""
    r, s = numeric_residuals(model, parameters, x, p, t0)
    bad = ~(np.abs(r) <= tol * s)
    if not bad.any():
        return ""
    b, k = (int(i) for i in np.argwhere(bad)[0])
    member = f" (batch member {b})" if r.shape[0] > 1 else ""
    return (f"{_kind(model, k)} {labels(model)[k]} is {r[b, k]:.6g}{member}, not 0")


def as_float(e) -> float:
    """A backend number as a float; NaN for the infinities of a division by zero."""
    try:
        return float(e)
    except (RuntimeError, TypeError, ValueError):  # SymEngine's zoo: "Not Implemented"
        return float("nan")


# -- linearization on the manifold ---------------------------------------------------------
def tangent_reduction(model, pt: dict, numeric: bool):
    """(independent state indices, T) for the tangent space of h = 0 at the point.

    T has one column per independent state and the model's states as rows (SymPy matrix,
    exact when not numeric); the dependent coordinates are the first choice, in the order
    of elimination (last coordinates first), whose constraint Jacobian is nonsingular at
    the point. Raises when the constraints are singular there (no independent choice)."""
    table = model.table
    H = [[table.diff(h, x).subs(pt) for x in model.x] for h in model.invariants]
    H = table.matrix_to_sympy(H)
    nx, m2 = len(model.x), len(model.invariants)
    m = m2 // 2
    # the coordinates are the states with a rate that is another state (q' = v)
    pos = [k for k, r in enumerate(model.rates) if r is not None and r in model.x]
    vel = [model.x.index(model.rates[k]) for k in pos]
    n = len(pos)
    if 2 * n != nx and 2 * m == m2 and numeric:
        return _reduced_speeds_tangent(model, H)
    if 2 * n != nx or 2 * m != m2:
        raise ModelError("linearize: the constraints of this model cannot be reduced (its "
                         "states are not coordinates and their velocities); linearize the "
                         "model formed with constraints='eliminate' instead")
    Phi = H.extract(list(range(m)), pos)
    chosen, undecided = None, []
    if numeric:  # the scale every candidate block is judged against
        s = np.linalg.svd(np.array(Phi.tolist(), dtype=float), compute_uv=False)
    for combo in combinations(reversed(range(n)), m):
        Pd = Phi.extract(list(range(m)), list(combo))
        if numeric:
            M = np.array(Pd.tolist(), dtype=float)
            if np.linalg.svd(M, compute_uv=False)[-1] > 1e-6 * max(s[0], 1e-300):
                chosen = combo
                break
        else:
            d = sp.simplify(Pd.det())
            if d.is_zero is False or (d.is_number and d != 0):
                chosen = combo
                break
            if d.is_zero is None:
                undecided.append(text(d))
    if chosen is None and undecided:
        raise ModelError(
            "linearize: cannot decide which coordinates are independent at this point (the "
            f"constraint Jacobian's determinant {undecided[0]} may vanish for some values "
            "of the parameters); give numeric params=..."
        )
    if chosen is None:
        raise ModelError(
            "linearize: the constraints " + "; ".join(labels(model)[:m]) + " are singular at "
            "this point (their Jacobian has rank below the number of constraints), so no "
            "coordinates are independent there; linearize at another point, or use "
            "independent coordinates"
        )
    dep = [pos[j] for j in chosen] + [vel[j] for j in chosen]
    ind = [k for k in range(nx) if k not in dep]
    Hd, Hi = H.extract(list(range(m2)), dep), H.extract(list(range(m2)), ind)
    if numeric:
        S = sp.Matrix(np.linalg.solve(np.array(Hd.tolist(), dtype=float),
                                      -np.array(Hi.tolist(), dtype=float)))
    else:
        S = (-Hd.LUsolve(Hi)).applyfunc(sp.cancel)
    T = sp.zeros(nx, len(ind))
    for c, k in enumerate(ind):
        T[k, c] = 1
    for r, k in enumerate(dep):
        T[k, :] = S[r, :]
    return ind, T


def _reduced_speeds_tangent(model, H):
    """(independent state indices, T) for a model whose states are every coordinate q and
    independent speeds u (holonomic constraints phi(q) = 0 reduced beside nonholonomic
    ones, ``state_space(independent=)``): its invariants are phi and their rates, which
    q' = T(q) u + c(q) makes zero for every (q, u), so the tangent space is ker Phi x R^k.
    The dependent states are coordinates, the last first, chosen greedily where they raise
    the rank of the constraint Jacobian (numeric H only)."""
    Hn = np.array(H.tolist(), dtype=float)
    nx = Hn.shape[1]
    scale = max(float(np.abs(Hn).max(initial=0.0)), 1e-300)
    rank = int(np.linalg.matrix_rank(Hn, tol=1e-9 * scale))
    positions = set(getattr(model.table, "x", ()))
    coords = [k for k, x in enumerate(model.x) if x in positions]
    dep: list[int] = []
    for k in reversed(coords):
        if len(dep) == rank:
            break
        trial = dep + [k]
        if np.linalg.matrix_rank(Hn[:, trial], tol=1e-9 * scale) == len(trial):
            dep = trial
    if len(dep) != rank:
        raise ModelError(
            "linearize: the constraints " + "; ".join(labels(model)[:len(model.invariants) // 2])
            + " are singular at this point (their Jacobian has rank below the number of "
            "constraints), so no coordinates are independent there; linearize at another "
            "point")
    ind = [k for k in range(nx) if k not in dep]
    Hd, Hi = Hn[:, dep], Hn[:, ind]
    S = -np.linalg.lstsq(Hd, Hi, rcond=None)[0]
    T = sp.zeros(nx, len(ind))
    for c, k in enumerate(ind):
        T[k, c] = 1
    for r, k in enumerate(dep):
        for c in range(len(ind)):
            T[k, c] = sp.Float(S[r, c])
    return ind, T


def on_manifold(model, pt: dict, numeric: bool, A, B, C, D, off: bool, f0=None):
    """(A_red, B_red, C_red, D, kept state indices, f0_red): the linear model on h = 0 (see
    the module docstring). Away from an equilibrium (``off``: the affine model about a
    steady motion, f0 = f(x0, u0) != 0) the same reduction holds when the point is on the
    manifold, f0 is tangent to it (H f0 = 0) and A maps its tangent space into itself,
    which the residual check below decides (upright straight running of a bicycle: the
    coordinates that advance, x, y and the wheel angles, are not in the constraint); where
    it does not, the tangent space moves along the motion, and the model is refused."""
    ind, T = tangent_reduction(model, pt, numeric)
    AT = A * T
    A_red = AT.extract(ind, list(range(T.cols)))
    B_red = B.extract(ind, list(range(B.cols)))
    # A T = T A_red and B = T B_red hold on the manifold (H A = K H, H B = 0): a check
    # that the point's tangent space is invariant, so that dropping the dependent rows
    # loses nothing
    residues = [AT - T * A_red, B - T * B_red]
    f0_red = None
    if f0 is not None:
        f0_red = f0.extract(ind, [0])
        residues.append(f0 - T * f0_red)
    if numeric:
        size = 1.0 + max((abs(float(e)) for Mx in (A, B) for e in Mx), default=0.0)
        ok = all(abs(float(e)) <= 1e-8 * size for R in residues for e in R)
    else:
        ok = all(sp.simplify(e) == 0 for R in residues for e in R)
    if not ok and off:
        pairs = [k for k, r in enumerate(model.rates) if r is not None and r in model.x]
        remedy = ("use constraints='eliminate' or independent coordinates (an angle), or "
                  "linearize at an equilibrium" if 2 * len(pairs) == len(model.x) else
                  "linearize at an equilibrium, or in coordinates that the constraints "
                  "leave free")
        raise ModelError(
            "linearize: at this point, away from an equilibrium, the linear model does not "
            "keep the tangent space of the constraints "
            + "; ".join(labels(model)[:len(model.invariants) // 2])
            + " (it moves along the motion: the coordinates that change enter the "
            f"constraints), so there is no affine model in independent coordinates; {remedy}"
        )
    if not ok:
        raise ModelError(
            "linearize: the linear model does not keep the constraints "
            + "; ".join(labels(model)) + " at this point (an input acting on them, or a "
            "point where they are not invariant); use constraints='eliminate' or "
            "independent coordinates"
        )
    if not numeric:
        A_red = A_red.applyfunc(sp.cancel)
    C_red = C * T
    if not numeric:
        C_red = C_red.applyfunc(sp.cancel)
    return A_red, B_red, C_red, D, ind, f0_red


# -- simulation ----------------------------------------------------------------------------
def check_initial(model, parameters, x, p, t0: float, rtol: float) -> None:
    """Refuse initial states off the invariants (beyond max(rtol, TOL) of each row's
    scale): the run would follow the constraint of another system, h = h(x0) (a different
    rod length with Baumgarte (0, 0)), and report no error."""
    bad = violation_message(model, parameters, x, p, t0, max(rtol, TOL))
    if bad:
        raise ModelError(
            f"x0 is off the constraints of this model: {bad} at the start. A model that "
            "keeps its constraints as invariants (formed with constraints='multipliers', or "
            "holonomic constraints reduced beside nonholonomic ones) holds them only from a "
            "state on them: start on the constraint (positions with phi = 0, velocities "
            "along it, Phi q' + phi_t = 0), or use independent coordinates / "
            "constraints='eliminate'"
        )


def drift_note(model, parameters, x, p, t: float) -> str:
    """For a failed run: a sentence naming the invariant that the state had left where it
    stopped (more than 1e-6 of its scale), else ""."""
    if not model.invariants or not np.all(np.isfinite(x)):
        return ""
    try:
        bad = violation_message(model, parameters, x, p, t, 1e-6)
    except (ArithmeticError, ValueError, TypeError):  # no evidence: say nothing more
        return ""
    if not bad:
        return ""
    return (f" The state had left the constraints there: {bad}; the run drifted off them "
            "(from a state or velocity off the constraint, an unstable Baumgarte "
            "stabilization, or a singular configuration of the constraints).")

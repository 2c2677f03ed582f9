"""The least-squares solve of trim: min |phi|^2 with each row scaled by its own size and the
point accepted by the residual rule; near or on a switching surface, solved on it with
sign(z) = mu in [-1, 1] (Filippov: bounded least squares)."""

from __future__ import annotations

import warnings

import numpy as np
import sympy as sp

from ...core.algebra import terms_of
from ...core.errors import EquilibriumError
from .operating_points import fractional_power_hint, residual_scale
from .surfaces import _describe_surface, _held_rows, _near, _snap, _surfaces_of


def _trim_point(model, args, value, is_fixed, names, row_names, phi, vals, time_value,
                tol):
    """(point, residual max|phi|, held signs) of :func:`trim` on the rows ``phi`` over the
    unknowns ``args`` (the states and inputs, then any closed contact's force), from
    ``value`` with ``is_fixed`` held; EquilibriumError when no point is accepted."""
    table = model.table
    free = np.flatnonzero(~is_fixed)
    shown = len(model.states) + len(model.inputs)  # the unknowns a message names

    r0 = _lambdify(table, args, phi)(value)
    if not np.all(np.isfinite(r0)):
        bad = ", ".join(row_names[i] for i in np.flatnonzero(~np.isfinite(r0)))
        at = ", ".join(f"{names[k]} = {value[k]:.6g}" for k in range(shown))
        raise EquilibriumError(
            f"trim: the equation of {bad} is not finite at the starting point ({at}); "
            f"start from another guess={fractional_power_hint(table, phi)}"
        )
    search = _Search(table, args, value, free, tol)
    surfaces = (_surfaces_of(model, vals, table.time, time_value, args)
                if table.nonsmooth or table.piecewise else [])
    ok, w, resid, held = _judged_on_surfaces(table, phi, surfaces, value, args, free, search,
                                             names, shown, tol)
    r = float(np.max(np.abs(resid)))
    if not ok:
        at = ", ".join(f"{names[k]} = {w[k]:.6g}" for k in range(shown))
        raise EquilibriumError(
            f"trim found no equilibrium: the smallest residual max|f| = {r:.3g} at {at}, with "
            f"{', '.join(names[k] for k in np.flatnonzero(is_fixed)) or 'nothing'} fixed. "
            "Try another guess=, or free an input that can balance the fixed states"
        )
    return w, r, held


class _Search:
    """Least squares on trim's rows over the free unknowns (the others held at ``value``):
    off the switching surfaces (:meth:`solve`) and on them, with each held sign an unknown
    mu in [-1, 1] (:meth:`solve_held`)."""

    def __init__(self, table, args, value, free, tol):
        self.table, self.args, self.value, self.free, self.tol = table, args, value, free, tol

    def full(self, z):
        w = self.value.copy()
        w[self.free] = z
        return w

    def solve(self, rows, start):
        """(accepted, point, residual of rows) of least squares on rows from start."""
        from scipy.optimize import least_squares  # imported here: it costs 0.3 s at start-up

        table, args, free, tol, full = self.table, self.args, self.free, self.tol, self.full
        jac = [[table.diff(p, a) for a in args] for p in rows]
        terms = [list(terms_of(p)) for p in rows]
        f_num = _lambdify(table, args, rows)
        j_num = _lambdify(table, args, [e for row in jac for e in row])
        t_num = _lambdify(table, args, [e for row in terms for e in row])
        row_of = np.repeat(np.arange(len(rows)), [len(r) for r in terms])

        def scale_at(w):
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=len(rows))
            return residual_scale(mags, j_num(w), w)

        def weight_at(w):
            # the rows' own sizes, without the unit floor of residual_scale (which would let
            # the solver stop at an error of 1e-16 units in a state of size 1e-4)
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=len(rows))
            J = j_num(w)
            size = mags + np.abs(J.reshape(len(rows), -1)) @ np.abs(w)
            size = np.where(np.isfinite(size) & (size > 0), size, residual_scale(mags, J, w))
            return 1.0 / np.where(np.isfinite(size) & (size > 0), size, 1.0)

        # Each row is divided by its scale (at the start, then once more at the point
        # found): the zero set is the same, and a model whose forces are 1e-12 is not
        # "converged" before it has moved. No gradient test (gtol=None): on such scaled rows
        # it stops short of the root; the steps (xtol) and the residual (ftol) decide. At a
        # flat minimum (J = 0, no root) SciPy's step divides 0/0 and warns; that point is
        # judged below like any other.
        z, ok, w, resid = start[free], False, start, f_num(start)
        if np.all(np.isfinite(resid)) and np.all(np.abs(resid) <= tol * scale_at(start)):
            return True, start, resid  # already a root (the snapped point on a surface)
        for _ in range(2):
            weight = weight_at(full(z))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = least_squares(lambda q, wt=weight: f_num(full(q)) * wt, z,
                                    jac=lambda q, wt=weight: (j_num(full(q)).reshape(
                                        len(rows), len(args))[:, free] * wt[:, None]),
                                    xtol=1e-15, ftol=1e-15, gtol=None, max_nfev=2000)
            z = sol.x
            w = full(z)
            resid = f_num(w)
            if np.all(np.isfinite(resid)):
                ok = bool(np.all(np.abs(resid) <= tol * scale_at(w)))
            if ok:
                break
        return ok, w, resid

    def solve_held(self, rows, gains, start):
        """(accepted, point, residual of rows, mu) of least squares on
        rows(w) + gains(w) @ mu = 0 over the free unknowns w and mu in [-1, 1]: one mu per
        sign(z) held on its surface z = 0 (Filippov; see :func:`_held_rows`)."""
        from scipy.optimize import least_squares  # imported here: it costs 0.3 s at start-up

        table, args, free, tol, full = self.table, self.args, self.free, self.tol, self.full
        nr, nm, na, nf = len(rows), len(gains[0]), len(args), free.size
        f_num = _lambdify(table, args, rows)
        j_num = _lambdify(table, args, [table.diff(p, a) for p in rows for a in args])
        g_num = _lambdify(table, args, [g for row in gains for g in row])
        dg_num = _lambdify(table, args, [table.diff(g, a) for row in gains for g in row
                                         for a in args])
        terms = [list(terms_of(p)) for p in rows]
        t_num = _lambdify(table, args, [e for row in terms for e in row])
        row_of = np.repeat(np.arange(nr), [len(r) for r in terms])

        def parts(q):
            w = full(q[:nf])
            mu = q[nf:]
            return w, mu, g_num(w).reshape(nr, nm)

        def resid_of(q):
            w, mu, G = parts(q)
            return f_num(w) + G @ mu

        def jac_full(q):
            w, mu, G = parts(q)
            J = j_num(w).reshape(nr, na) + np.einsum("rma,m->ra",
                                                      dg_num(w).reshape(nr, nm, na), mu)
            return J, G

        def scale_at(q):
            # the terms of each row, the held forces |c_j mu_j| among them, and the slopes
            w, mu, G = parts(q)
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=nr) \
                + np.abs(G) @ np.abs(mu)
            J, G = jac_full(q)
            return residual_scale(mags, np.hstack([J, G]), np.concatenate([w, mu]))

        def accepted(q):
            r = resid_of(q)
            return bool(np.all(np.isfinite(r)) and np.all(np.abs(r) <= tol * scale_at(q)))

        w0, _, G0 = parts(np.concatenate([start[free], np.zeros(nm)]))
        f0 = f_num(w0)
        if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(G0))):
            return False, start, f0, np.zeros(nm)
        # the signs that balance the start best (a start inside the band is a root as it is)
        mu0 = np.clip(np.linalg.lstsq(G0, -f0, rcond=None)[0], -1.0, 1.0)
        q = np.concatenate([start[free], mu0])
        if accepted(q):
            return True, start, resid_of(q), mu0
        lower = np.concatenate([np.full(nf, -np.inf), -np.ones(nm)])
        upper = np.concatenate([np.full(nf, np.inf), np.ones(nm)])
        ok = False
        for _ in range(2):
            scale = scale_at(q)
            weight = 1.0 / np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)

            def jac(p, wt=weight):
                J, G = jac_full(p)
                return np.hstack([J[:, free], G]) * wt[:, None]

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = least_squares(lambda p, wt=weight: resid_of(p) * wt, q, jac=jac,
                                    bounds=(lower, upper), xtol=1e-15, ftol=1e-15,
                                    gtol=None, max_nfev=2000)
            q = sol.x
            ok = accepted(q)
            if ok:
                break
        return ok, full(q[:nf]), resid_of(q), q[nf:]


def _judged_on_surfaces(table, phi, surfaces, value, args, free, search, names, shown, tol):
    """(accepted, point, residual of phi, held signs) of the smooth solve from ``value``,
    judged on the switching surfaces that the guess or the point found lies on within
    rounding; EquilibriumError when a point accepted off a surface is none on it."""
    ok, w, resid, held = False, value, None, {}
    solve, solve_held = search.solve, search.solve_held
    # A guess on a surface of sign(v) (friction at rest, v = 0) is judged there first, with
    # sign(v) any value in [-1, 1] (Filippov: the stick band): a guess inside the band is
    # an equilibrium as it is, and the smooth solve (sign(0) = 0) would move it
    on = _near(table, args, surfaces, value, tol)
    if on:
        ok, w, resid, held = _solve_on(table, phi, surfaces, on, value, args, free, solve,
                                       solve_held, modes_only=True)
    judged = ok  # accepted on the guess's surfaces
    if not ok:
        held = {}
        ok, w, resid = solve(phi, value)
    # A switching surface (v = 0 of sign(v)) within rounding of the point decides the
    # verdict: v = -6e-33 takes sign(v) = -1, a value the model has only off the surface,
    # so a "root" there is an artefact. The point is judged on the surface itself, with the
    # functions' values there (sign and Heaviside any value of their range, |0| = 0, the
    # Piecewise branch whose condition holds with equality): the surfaces are added as
    # equations and the on-surface rows solved. From a guess on a surface (v = 0 exactly)
    # the smooth solve cannot move along it (the sign jumps), so the on-surface solve is
    # tried there too.
    near = [] if judged else _near(table, args, surfaces, w, tol)
    if not ok or near:
        for start in ([w] if ok else [value, w]):
            on = near if ok else sorted(set(_near(table, args, surfaces, start, tol))
                                        | set(near))
            if not on:
                continue
            ok2, w2, resid2, held2 = _solve_on(table, phi, surfaces, on, start, args, free,
                                               solve, solve_held)
            if ok2:
                ok, w, resid, held = True, w2, resid2, held2
                break
        else:
            if ok:
                where = "; ".join(_describe_surface(table, phi, surfaces[i]) for i in near)
                at = ", ".join(f"{names[k]} = {w[k]:.6g}" for k in range(shown))
                raise EquilibriumError(
                    f"trim: the point found ({at}) lies within rounding of a switching "
                    f"surface ({where}), where only the sign of a rounding error made the "
                    "residual vanish; on the surface itself it is no equilibrium. Try "
                    "another guess= away from the surface"
                )
    return ok, w, resid, held


def _solve_on(table, phi, surfaces, on, start, args, free, solve, solve_held,
              modes_only=False):
    """(accepted, point, residual of phi, {sign term: mu}) of the solve on the surfaces
    ``on``: the surfaces become equations, the rows take their values there, and each
    sign(z) of a surface is an unknown mu in [-1, 1] (:func:`_held_rows`); from ``start``
    snapped onto the surfaces that are one free unknown (v = 0), so that v = 6e-33 does not
    weigh the row v by 1e32. With ``modes_only``, only when a sign or Heaviside is held
    (otherwise: not accepted, nothing tried)."""
    chosen = [surfaces[i] for i in on]
    rows, gains, terms = _held_rows(table, phi, chosen)
    begin = _snap(start, chosen, args, free)
    if not terms and modes_only:
        return False, start, None, {}
    if not terms:
        ok, w, resid = solve(rows + chosen, begin)
        return ok, _snap(w, chosen, args, free), resid[:len(phi)], {}
    zero = [table.to_backend(sp.S.Zero, "trim")] * len(terms)
    ok, w, resid, mu = solve_held(rows + chosen, gains + [zero] * len(chosen), begin)
    # the value of each term: sign(w) = mu, Heaviside(w) = (1 + mu)/2
    return (ok, _snap(w, chosen, args, free), resid[:len(phi)],
            {term: float((1 + m) / 2 if isinstance(term, sp.Heaviside) else m)
             for term, m in zip(terms, mu, strict=True)})


def _lambdify(table, args, exprs):
    """A numeric function of a flat argument vector (SymEngine's Lambdify where possible)."""
    if table.backend == "symengine":
        import symengine as se

        fn = se.Lambdify(args, exprs, real=True)
        return lambda w: np.asarray(fn(w), dtype=float).ravel()
    fn = sp.lambdify([args], exprs, modules=["scipy", "numpy"])
    return lambda w: np.asarray(fn(w), dtype=float).ravel()

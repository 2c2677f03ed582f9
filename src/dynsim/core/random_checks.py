"""Numeric checks of symbolic results at random points, failing closed.

An analytic expression that vanishes at a random point is zero with probability one, so
identities (same dynamics, a conserved quantity) and generic properties (a nonsingular
mass matrix) are checked at a few random points. A point where the expressions do not
evaluate to finite real numbers (a sqrt of a negative number there) is no evidence either
way: another point is drawn, and a check that finds too few points it can decide raises
(:func:`inconclusive`) instead of passing.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import symengine as se
import sympy as sp

from .algebra import SymbolTable, display_name
from .errors import ModelError
from .sparse import SparseRows

RANDOM_TRIES = 16  # random points drawn at most, for checks that skip points that fail


def random_point(table: SymbolTable, seed: int = 0) -> dict:
    """Random numeric values for every backend symbol of a table (see :func:`shared_point`)."""
    return shared_point([table], seed)[0]


def evaluate(exprs, values: Mapping) -> np.ndarray | None:
    """Numeric values of backend expressions at a point, or None if they do not evaluate
    to finite real numbers there. None is no evidence either way: a caller drawing random
    points skips such a point and draws another (see :data:`RANDOM_TRIES`)."""
    out = _substituted(exprs, values)
    if out is None:
        out = _lambdified(exprs, values)
    if out is not None:
        return out
    try:  # each with the values of its own symbols (the whole point per entry is O(n^2))
        out = np.array([complex(e.subs({s: values[s] for s in e.free_symbols if s in values}))
                        for e in exprs])
    except (TypeError, ValueError, RuntimeError, ZeroDivisionError, OverflowError):
        return None
    if not np.all(np.isfinite(out)) or np.any(np.abs(out.imag) > 1e-12 * (1 + np.abs(out.real))):
        return None
    return out.real


#: Up to this many (expressions x symbols) a point is evaluated by substituting numbers
#: (SymEngine folds them as it goes), beyond it by one Lambdify: its set-up costs about a
#: millisecond, twenty for a rolling disc's 22 entries, where substitution takes one.
_SUBSTITUTE_UP_TO = 20000


def _substituted(exprs, values: Mapping) -> np.ndarray | None:
    """Small SymEngine expressions at a point by substituting floats, or None (large sets,
    SymPy expressions, or a value that is not a finite real: the caller decides)."""
    exprs = list(exprs)
    if (not exprs or len(exprs) * max(len(values), 1) > _SUBSTITUTE_UP_TO
            or not all(isinstance(e, se.Basic) for e in exprs)):
        return None
    numbers = {k: se.RealDouble(float(v)) for k, v in values.items()}
    try:
        out = np.array([float(e.xreplace(numbers)) for e in exprs])
    except (TypeError, ValueError, RuntimeError, ZeroDivisionError, OverflowError):
        return None
    return out if np.all(np.isfinite(out)) else None


def _lambdified(exprs, values: Mapping) -> np.ndarray | None:
    """SymEngine expressions evaluated in one compiled call, or None when they cannot be
    (SymPy expressions, functions SymEngine cannot evaluate, a complex or non-finite
    value: the caller then substitutes, or skips the point)."""
    exprs = list(exprs)
    if not exprs or not all(isinstance(e, se.Basic) for e in exprs):
        return None
    keys = list(values)
    try:
        f = se.Lambdify(keys, exprs, backend="lambda")
        out = np.asarray(f([float(values[k]) for k in keys]), dtype=float).ravel()
    except Exception:  # noqa: BLE001 - SymEngine raises several kinds; the slow path decides
        return None
    return out if np.all(np.isfinite(out)) else None


def inconclusive(what: str, tried: int, detail: str | None = None) -> ModelError:
    """The error of a random-point check that found too few points where it could decide;
    ``detail`` replaces the default reason (expressions that do not evaluate)."""
    if detail is not None:
        return ModelError(f"{what} is inconclusive after {tried} points: {detail}")
    return ModelError(
        f"{what} cannot be checked: the expressions do not evaluate to finite real numbers "
        f"at enough of {tried} random points (states and inputs in +-[0.2, 10], parameters "
        "in [0.5, 2]), e.g. a sqrt or log whose argument is negative there; an unchecked "
        "model is not accepted. Check the expressions' domain, or write them so that they "
        "are real for typical values"
    )


def inertial_coordinates(M: SparseRows) -> list[int]:
    """Indices of coordinates whose acceleration appears in the equations (nonzero column)."""
    return sorted({j for _, j, _ in M.entries()})


def check_inertia(table: SymbolTable, M: SparseRows, coords, points: int = 4,
                  constraint_rows=None, hint: str = "") -> None:
    """Reject a kinetic energy that is not positive definite in the velocities that carry it.

    Coordinates with no inertia at all (a massless junction) are allowed: they become
    first-order or algebraic states. The rest must have a mass matrix that is positive
    definite somewhere: it is evaluated at random numeric points, and rejected only when it
    fails at every one (definiteness may hinge on the parameters, e.g. coupled inductors
    need L12^2 < L1 L2, which random values need not respect).

    With holonomic constraints (``constraint_rows``, their Jacobian Phi) only the motions
    they allow need inertia: Z^T M Z positive definite for Z spanning the null space of
    Phi, which makes the system [[M, Phi^T], [Phi, 0]] of the multipliers nonsingular (a
    unit quaternion's four coordinates: no inertia along q itself, which |q| = 1 forbids).
    ``hint`` ends the error (what the describer knows of the coordinates).
    """
    idx = inertial_coordinates(M)
    if not idx:
        return
    m = len(idx)
    at = {j: k for k, j in enumerate(idx)}
    # the entries that are not structurally zero (a chain's mass matrix is diagonal); a mass
    # matrix from energies is symmetric: evaluate one triangle only
    held = [(at[i], at[j], e) for i, j, e in M.entries() if i in at and j in at]
    symmetric = all(M[idx[b]][idx[a]] == e for a, b, e in held)
    pairs = [(a, b) for a, b, _ in held if not symmetric or b >= a]
    first = None
    valid = 0
    phi_entries = [row[j] for row in (constraint_rows or []) for j in idx]
    for seed in range(RANDOM_TRIES):
        if valid == points:
            break
        at_point = random_point(table, seed)
        num = evaluate([M[idx[a]][idx[b]] for a, b in pairs] + phi_entries, at_point)
        if num is None:  # no evidence: draw another point
            continue
        num, phi_num = num[:len(pairs)], num[len(pairs):]
        valid += 1
        Mi = _mass_matrix(m, pairs, num, symmetric)
        spectrum = _indefinite_spectrum(Mi, phi_num if phi_entries else None)
        if spectrum is None:
            return
        if first is None:
            first = (Mi, *spectrum)
    if first is None:
        raise inconclusive("that the kinetic energy is positive definite (the mass matrix)",
                           RANDOM_TRIES)
    raise _indefinite_error(first, idx, coords, bool(phi_entries), hint)


def _mass_matrix(m: int, pairs: list, values, symmetric: bool) -> np.ndarray:
    """The m x m numeric mass matrix from its entries at ``pairs`` (one triangle when
    ``symmetric``)."""
    Mi = np.zeros((m, m))
    for (a, b), value in zip(pairs, values, strict=True):
        Mi[a, b] = value
        if symmetric:
            Mi[b, a] = value
    return Mi


def _indefinite_spectrum(Mi: np.ndarray, phi_num) -> tuple | None:
    """None when the mass matrix is positive definite (on the null space of the constraint
    Jacobian ``phi_num``, if given); else its symmetric part's (eigenvalues, eigenvectors,
    scale)."""
    m = Mi.shape[0]
    S = (Mi + Mi.T) / 2
    # sufficient and O(n^3 / 3), not eigh's full spectrum: the row sums bound |w|, so a
    # Cholesky factor of S - 1e-10 bound I proves w_min > 1e-10 max |w|
    bound = max(float(np.max(np.sum(np.abs(S), axis=1))), 1e-300)
    try:
        np.linalg.cholesky(S - 1e-10 * bound * np.eye(m))
        return None
    except np.linalg.LinAlgError:
        pass
    w, vecs = np.linalg.eigh(S)
    scale = max(np.max(np.abs(w)), 1e-300)
    if w[0] > 1e-10 * scale:
        return None
    if phi_num is not None:  # the allowed motions: the null space of Phi
        _, sv, vt = np.linalg.svd(np.reshape(phi_num, (-1, m)))
        rank = int(np.sum(sv > 1e-10 * max(float(sv[0]), 1e-300))) if sv.size else 0
        Z = vt[rank:].T
        if Z.shape[1] == 0 or np.linalg.eigvalsh(Z.T @ S @ Z)[0] > 1e-10 * scale:
            return None
    return w, vecs, scale


def _indefinite_error(first: tuple, idx: list, coords, constrained: bool,
                      hint: str) -> ModelError:
    """What is wrong with the mass matrix (``first``: it and its spectrum at the first
    point), in the coordinates' names: a coordinate without inertia of its own, or the
    velocity combination of the null (or negative) eigenvector."""
    Mi, w, vecs, scale = first
    null = vecs[:, 0] / np.max(np.abs(vecs[:, 0]))
    terms = [f"{c:+.3g}*{display_name(coords[idx[k]])}'" for k, c in enumerate(null)
             if abs(c) > 1e-8]
    no_own = [display_name(coords[j]) for k, j in enumerate(idx)
              if abs(Mi[k, k]) <= 1e-12 * scale]
    if no_own:
        what = (f"coordinate {', '.join(no_own)} lacks inertia of its own (T has no "
                "square of its velocity) yet its velocity is coupled to the others")
    elif len(terms) == 1:
        name = display_name(coords[idx[int(np.argmax(np.abs(null)))]])
        what = f"coordinate {name} lacks inertia of its own"
    elif w[0] < -1e-10 * scale:
        what = "motion along " + " ".join(terms) + " has negative kinetic energy"
    else:
        what = "the velocity combination " + " ".join(terms) + " carries no inertia"
    kind = "singular" if abs(w[0]) <= 1e-10 * scale else "indefinite (negative inertia)"
    allowed = " (also along the motions the constraints allow)" if constrained else ""
    return ModelError(
        f"the kinetic energy is not positive definite in the velocities{allowed}: the mass "
        f"matrix is {kind}; {what}, so the accelerations are not determined. Check T, or "
        "remove a coordinate that is fixed by the others" + (f"; {hint}" if hint else "")
    )



def shared_point(tables: list[SymbolTable], seed: int) -> list[dict]:
    """One random point, the same user values, expressed in each table's backend symbols.

    Parameters are drawn in [0.5, 2] (they are positive); coordinates, velocities, inputs
    and time in +-[0.2, 1] (seeds 0-3) or +-[0.2, 10] (later seeds), away from 0, where
    singular configurations (sin q = 0) sit.
    """
    rng = np.random.default_rng(1000 + seed)
    # the first points stay near the origin; later ones (drawn when earlier ones did not
    # evaluate) reach further out, past domain limits such as sqrt(x - 5)
    reach = 1.0 if seed < 4 else 10.0
    user_values: dict = {}
    out = []
    for table in tables:
        params = set(table.parameters)
        values = {}
        # each atom's printed name once per table (printing costs more than the draw)
        keys = table.__dict__.setdefault("_point_keys", {})
        for user in table.atoms:
            key = keys.get(user)
            if key is None:
                key = keys[user] = str(user)
            if key not in user_values:
                if user in params:
                    user_values[key] = float(rng.uniform(0.5, 2.0))
                else:
                    user_values[key] = float(rng.uniform(0.2, reach)
                                             * rng.choice([-1.0, 1.0]))
            values[table.backend_of(user)] = user_values[key]
        out.append(values)
    return out


def surface_points(tables: list[SymbolTable], surfaces, seeds=range(4),
                   offsets=(1e-3, 0.1, 1.0)):
    """Points on both sides of each switching surface, one dict per table (as
    :func:`shared_point`).

    ``surfaces`` are SymPy expressions s in the user's atoms. From a random point, one
    state, velocity, input or t of s at a time is moved to each real root z* of s = 0
    (the others kept) and then to z* +- d (1 + |z*|) for each offset d: a bump stop
    Max(x - 1, 0) is probed at x = 1 +- 0.001, 1 +- 0.1, 1 +- 1, however far 1 lies from
    the random points. Surfaces whose root cannot be found are skipped (no point is made).
    """
    atoms = {}
    params = set()
    for table in tables:
        for a in table.atoms:
            atoms.setdefault(str(a), a)
        params |= {str(p) for p in table.parameters}
    w = sp.Dummy("w", real=True)
    for seed in seeds:
        base = shared_point(tables, seed)
        user = {}
        for table, values in zip(tables, base, strict=True):
            for a in table.atoms:
                user[str(a)] = values[table.backend_of(a)]
        for s in surfaces:
            present = [n for n, a in atoms.items() if s.has(a)]
            for name in (n for n in present if n not in params):
                rule = {atoms[n]: user[n] for n in present if n != name}
                rule[atoms[name]] = w
                try:
                    roots = sp.solve(s.xreplace(rule), w)
                except Exception:  # noqa: BLE001 - no closed-form root: no point from it
                    continue
                for r in roots:
                    try:
                        z = complex(r)
                    except (TypeError, ValueError):
                        continue
                    if abs(z.imag) > 1e-12 * (1 + abs(z.real)):
                        continue
                    for d in offsets:
                        for side in (-1.0, 1.0):
                            moved = dict(user)
                            moved[name] = z.real + side * d * (1 + abs(z.real))
                            yield [{table.backend_of(a): moved[str(a)] for a in table.atoms}
                                   for table in tables]

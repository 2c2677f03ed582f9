"""The linear time-invariant fast path: numeric sparse matrices of an LTI model, and its
exact response to piecewise-constant inputs by the action of the matrix exponential.

A model E(x, t) x' = phi(x, u, t), y = g(x, u, t) is linear time-invariant (LTI) when E is
constant and phi and g are affine in z = (x, u) with constant coefficients:

    E x' = J x + K u + f,        y = C x + D u + h.

That is decided structurally, row by row, in O(nnz): every derivative d phi_i / d z_j that
is not zero must be free of x, u and t, and so must the remainder phi_i - sum_j z_j
d phi_i / d z_j (floor(x) has the derivative 0 and is not affine); t may not appear at
all, and every other symbol must be a parameter (not a relay's held output, a contact
force or a multiplier). The coefficients are kept symbolic (one sparse row per equation)
and evaluated per parameter set; nothing N x N is formed.

Between the instants where an input jumps the inputs are constant, and with
A = E^-1 J and b = E^-1 (K u + f) the augmented system

    d/dt [x; 1] = [[A, b], [0, 0]] [x; 1]

has the exact solution [x(t); 1] = exp((t - a) [[A, b], [0, 0]]) [x(a); 1]. Its action on
the vector is computed without forming the exponential, by the truncated Taylor series
with scaling of Al-Mohy and Higham ("Computing the action of the matrix exponential",
SIAM J. Sci. Comput. 33, 2011; ``scipy.sparse.linalg.expm_multiply``), to double
precision: the response is exact to rounding, with no step size and no tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from scipy.linalg import expm
from scipy.sparse.linalg import expm_multiply, splu

from ..contract.model import contract_of
from ..core.errors import ModelError, NotLinear
from ..core.sparse import SparseRows
from ..core.symbols import Held

# relative agreement of two spacings of the output times for one grid of the exponential
_UNIFORM = 1e-9
# up to this many states a grid of times steps by the dense exp(h [[A, b], [0, 0]]),
# formed once per grid (scaling and squaring, scipy.linalg.expm) and applied by a product
# per time, as python-control's forced_response does; beyond, its action on the vector
_DENSE_STATES = 200


@dataclass(frozen=True)
class LTIStructure:
    """The symbolic coefficients of E x' = J x + K u + f, y = C x + D u + h (backend
    expressions in the parameters only; zeros are not held)."""

    E: SparseRows
    J: SparseRows
    K: SparseRows
    f: tuple
    C: SparseRows
    D: SparseRows
    h: tuple
    parameters: tuple       # backend symbols of the parameters that appear


@dataclass(frozen=True)
class LTIForm:
    """E x' = J x + K u + f, y = C x + D u + h in numbers (scipy.sparse CSR matrices)."""

    E: sps.csr_matrix
    J: sps.csr_matrix
    K: sps.csr_matrix
    f: np.ndarray
    C: sps.csr_matrix
    D: sps.csr_matrix
    h: np.ndarray

    def explicit(self) -> tuple[sps.csr_matrix | np.ndarray, sps.csr_matrix | np.ndarray,
                                np.ndarray]:
        """(A, B, c) of x' = A x + B u + c: A = E^-1 J, B = E^-1 K, c = E^-1 f. A diagonal
        E (unit rows and masses, the usual case) is divided out and A stays sparse; any
        other E is factored once by a sparse LU, and A is dense."""
        d = self.E.diagonal()
        off = self.E - sps.diags(d)
        if np.all(d != 0) and off.count_nonzero() == 0:
            inv = sps.diags(1.0 / d)
            return (inv @ self.J).tocsr(), (inv @ self.K).tocsr(), self.f / d
        try:
            lu = splu(self.E.tocsc())
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise ModelError(
                "the mass matrix E is singular: the model has algebraic rows, which the "
                "exponential of an ODE does not cover; use method='Radau'") from exc
        n = self.E.shape[0]
        A = lu.solve(self.J.toarray()) if n else np.zeros((0, 0))
        B = lu.solve(self.K.toarray()) if self.K.shape[1] else np.zeros((n, 0))
        return A, B, lu.solve(self.f)


def structure(model) -> LTIStructure:
    """The LTI structure of ``model`` (cached on it), or :class:`NotLinear` naming the first
    row or output that is not affine in the states and inputs with constant coefficients."""
    model = contract_of(model)
    found = model.cache.get("lti")
    if found is None:
        found = _structure(model)
        model.cache["lti"] = found
    if isinstance(found, NotLinear):
        raise found
    return found


def _structure(model) -> LTIStructure | NotLinear:
    table, time = model.table, model.time
    zero = table.sympify(0)
    if model.invariants:
        return NotLinear("the model holds constraints (multipliers), whose algebraic rows "
                         "the exponential of an ODE does not cover")
    if model.events:
        return NotLinear("the model carries events of its own ("
                         f"{', '.join(e.label for e in model.events)}), whose jumps the "
                         "exponential of an ODE does not cover")
    if model.samples:
        return NotLinear("the model holds a sampled controller, whose updates at the "
                         "sample instants the exponential of an ODE does not cover")
    params = {table.backend_of(p) for p in model.parameters if not isinstance(p, Held)}
    held = {table.backend_of(p): p for p in model.parameters if isinstance(p, Held)}
    xs = {s: k for k, s in enumerate(model.x)}
    us = {s: k for k, s in enumerate(model.u)}
    n, m = len(model.x), len(model.u)
    check_rest = table.nonsmooth or table.piecewise

    def foreign(e, where: str) -> NotLinear | None:
        for s in e.free_symbols:
            if s == time:
                return NotLinear(f"{where} depends on time t explicitly")
            if s in held:
                return NotLinear(f"{where} holds {held[s].name}, a value the simulator holds "
                                 "(a relay, a play operator or a contact force)")
            if s not in params and s not in xs and s not in us:
                return NotLinear(f"{where} holds {table.to_sympy(s)}, which is not a "
                                 "state, input or parameter")
        return None

    def affine(e, where: str):
        if e.is_Number:
            return {}, {}, e
        bad = foreign(e, where)
        if bad:
            return bad
        jx, ju = {}, {}
        for s in e.free_symbols:
            row = jx if s in xs else ju if s in us else None
            if row is None:
                continue
            d = table.diff(e, s)
            if not d.is_Number and any(w in xs or w in us or w == time
                                       for w in d.free_symbols):
                return NotLinear(f"{where} is not linear in {table.to_sympy(s)} (its "
                                 f"derivative is {table.to_sympy(d)})")
            if not (d.is_Number and d == 0):
                row[xs[s] if s in xs else us[s]] = d
        zeros = {s: zero for s in e.free_symbols if s in xs or s in us}
        const = e.subs(zeros) if zeros else e
        if check_rest:  # a piecewise-constant function of the state has derivative 0
            rest = (e - const - sum((c * model.x[k] for k, c in jx.items()), zero)
                    - sum((c * model.u[k] for k, c in ju.items()), zero)).expand()
            if any(w in xs or w in us for w in rest.free_symbols):
                return NotLinear(f"{where} is not affine in the states and inputs (it holds "
                                 f"{table.to_sympy(e)})")
        return jx, ju, const

    for i, j, e in model.E.entries():
        if not e.is_Number:
            bad = foreign(e, f"the mass matrix entry E[{model.state_names[i]}, "
                             f"{model.state_names[j]}]")
            if bad is None and any(s in xs or s in us for s in e.free_symbols):
                bad = NotLinear(f"the mass matrix entry E[{model.state_names[i]}, "
                                f"{model.state_names[j]}] depends on the state")
            if bad:
                return bad
    def split(exprs, names):
        """(x-coefficient rows, u-coefficient rows, constants) of exprs, or NotLinear."""
        parts = ([], [], [])
        for name, e in zip(names, exprs, strict=True):
            got = affine(e, name)
            if isinstance(got, NotLinear):
                return got
            for part, piece in zip(parts, got, strict=True):
                part.append(piece)
        return parts

    rates = split(model.phi, [f"the rate equation of state {s}" for s in model.state_names])
    if isinstance(rates, NotLinear):
        return rates
    outs = split(model.outputs.values(), [f"output {name}" for name in model.outputs])
    if isinstance(outs, NotLinear):
        return outs
    (J, K, f), (C, D, h) = rates, outs
    used = set()
    for e in [*model.E.values(), *(c for r in J + K + C + D for c in r.values()), *f, *h]:
        if not e.is_Number:
            used |= e.free_symbols
    return LTIStructure(E=model.E, J=SparseRows(J, n, zero), K=SparseRows(K, m, zero),
                        f=tuple(f), C=SparseRows(C, n, zero), D=SparseRows(D, m, zero),
                        h=tuple(h), parameters=tuple(sorted(used & params, key=str)))


def form(model, params: dict) -> LTIForm:
    """The numeric LTI form at the parameter values ``params`` (backend symbol -> value, as
    :meth:`dynsim.contract.model.ImplicitModel.resolve_params` gives them); O(nnz)."""
    st = structure(model)
    missing = [str(model.table.to_sympy(p)) for p in st.parameters if p not in params]
    if missing:
        raise ModelError(f"numeric values are needed for parameter(s) {', '.join(missing)}: "
                         "pass params={...} with a value for each")
    vals = {p: params[p] for p in st.parameters}
    memo: dict = {}

    def num(e) -> float:
        if e.is_Number:
            return float(e)
        v = memo.get(e)
        if v is None:
            try:
                v = float(e.subs(vals))
            except (RuntimeError, TypeError, ValueError):  # SymEngine's zoo
                v = float("nan")
            memo[e] = v
        return v

    def matrix(rows: SparseRows, what: str) -> sps.csr_matrix:
        i, j, v = [], [], []
        for r, c, e in rows.entries():
            i.append(r)
            j.append(c)
            v.append(num(e))
        out = sps.csr_matrix((v, (i, j)), shape=(len(rows), rows.ncols))
        if not np.all(np.isfinite(out.data)):
            raise ModelError(f"{what} is not finite at these parameter values (a division "
                             "by zero?): check params")
        return out

    def vector(es, what: str) -> np.ndarray:
        out = np.array([num(e) for e in es], dtype=float)
        if not np.all(np.isfinite(out)):
            raise ModelError(f"{what} is not finite at these parameter values: check params")
        return out

    return LTIForm(E=matrix(st.E, "the mass matrix"), J=matrix(st.J, "dphi/dx"),
                   K=matrix(st.K, "dphi/du"), f=vector(st.f, "the constant forcing"),
                   C=matrix(st.C, "dg/dx"), D=matrix(st.D, "dg/du"),
                   h=vector(st.h, "the outputs' constant terms"))


def response(lti: LTIForm, x0: np.ndarray, segments: list[tuple[float, float, np.ndarray]],
             times: np.ndarray) -> tuple[np.ndarray, int, str]:
    """The exact states at ``times`` from x(a0) = x0, the inputs constant at u on each
    segment (a, b, u) of the span (contiguous, in order, from a0; the times increase and
    lie in the span).

    Returns (the states at the times reached, the number of exponential actions, a failure
    message or ""). A state that overflows (an unstable model run far) ends the run there:
    what was computed before it is returned."""
    A, B, c = lti.explicit()
    n = len(x0)
    A = A if sps.issparse(A) else sps.csr_matrix(A)
    out = np.empty((len(times), n))
    z = np.append(np.asarray(x0, dtype=float), 1.0)
    done = int(np.searchsorted(times, segments[0][0], side="right"))
    out[:done] = x0  # the times at the start
    actions = 0
    for a, b, u in segments:
        if done == len(times):
            break
        bu = (B @ u if B.shape[1] else np.zeros(n)) + c
        aug = sps.bmat([[A, sps.csr_matrix(bu.reshape(n, 1))],
                        [None, sps.csr_matrix((1, 1))]], format="csr")
        k = int(np.searchsorted(times, b, side="right"))
        targets = times[done:k]
        if not len(targets) or targets[-1] < b:  # b ends the segment: the next starts there
            targets = np.append(targets, b)
        zs, used = _advance(aug, z, a, targets)
        actions += used
        bad = np.flatnonzero(~np.all(np.isfinite(zs), axis=1))
        if bad.size:
            good = min(int(bad[0]), k - done)
            out[done:done + good] = zs[:good, :n]
            return out[:done + good], actions, (
                f"the state is not finite at t = {targets[int(bad[0])]:.6g}: the response "
                "grows beyond the range of doubles (an unstable model run far)")
        out[done:k] = zs[:k - done, :n]
        done = k
        z = zs[-1]
    return out[:done], actions, ""


def _advance(aug, z, a: float, targets: np.ndarray) -> tuple[np.ndarray, int]:
    """exp((t - a) aug) z at each t of ``targets`` (increasing, >= a): a run of equally
    spaced times is one grid from the last state reached (see _DENSE_STATES)."""
    rows, actions = [], 0
    k, here = 0, a
    while k < len(targets):
        h = targets[k] - here
        if h == 0:  # a repeated time
            rows.append(z[None, :])
            k += 1
            continue
        j = k + 1
        while j < len(targets) and abs((targets[j] - targets[j - 1]) - h) <= _UNIFORM * h:
            j += 1
        if aug.shape[0] <= _DENSE_STATES + 1:
            step = expm((aug * h).toarray())
            zs = np.empty((j - k, len(z)))
            with np.errstate(over="ignore", invalid="ignore"):  # response() reports it
                for r in range(j - k):
                    z = step @ z
                    zs[r] = z
            rows.append(zs)
        elif j - k == 1:
            z = expm_multiply(aug * h, z)
            rows.append(z[None, :])
        else:  # here + h, ..., here + (j - k) h in one call
            zs = expm_multiply(aug, z, start=0.0, stop=h * (j - k), num=j - k + 1,
                               endpoint=True)
            rows.append(zs[1:])
            z = zs[-1]
        actions += 1
        here = targets[j - 1]
        k = j
    return np.vstack(rows) if rows else np.zeros((0, len(z))), actions

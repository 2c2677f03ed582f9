"""The continuous extension of a run: its dense output as piecewise Chebyshev polynomials.

Every integrator of the compiled runner continues its solution over each accepted step by a
polynomial in theta = (t - t_k) / h of degree at most 7 (Dormand-Prince 5(4): 4, DOP853: 7,
Radau IIA: 3, the symplectic methods' cubic Hermite: 3). Sampled at N = ``NODES`` = 16
Chebyshev points of the first kind inside the step, s_j = cos(pi (j + 1/2) / N), that
polynomial (degree <= 7 < N) is recovered exactly (to rounding) as sum_k c_k T_k(s), with
s the step mapped to [-1, 1]: the states between the solver's output points are the
solver's own interpolant, not a spline through its points. Outputs and inputs, smooth
functions of t and the states within a step (switches, events and input edges end steps),
get the same degree-15 interpolant (exact for an output quadratic in the states), whose
error is checked: at the N - 1 points interleaved with the nodes and at
both ends of every step it must agree with the run to ``CHECK_FRACTION`` of the run's rtol
times the variable's scale, else that variable's figures are refused (``DenseOutputError``,
naming it and the step). The states must agree to rounding: the rerun took the same steps.

On these pieces every figure is read exactly: values at any time (``at``), all crossings of
a level (``crossings``: the real roots of each piece, from its Chebyshev companion matrix,
polished by Newton's method), extrema (``extremum``: the pieces' ends and the roots of the
variables' rates, the model's own x' = f and y' = dh/dx f + dh/dt + dh/du u' interpolated at
the same nodes, which are as exact as the states; else of the value's interpolant's
derivative, an order less exact) and integrals (``integral``: Gauss-Legendre with N points
per piece, exact for polynomials of degree 2 N - 1).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.polynomial import chebyshev as C

from ..core.errors import DenseOutputError, ModelError

#: Chebyshev nodes per step: twice the highest dense-output degree of the integrators, plus 2
NODES = 16
#: an output's or input's interpolant must agree with the run to this fraction of rtol
CHECK_FRACTION = 1e-2
#: ... and never tighter than this relative to the variable's scale (rounding)
CHECK_FLOOR = 1e-11

_J = np.arange(NODES)
#: the nodes s_j in [-1, 1] and the check points between them (the extrema of T_N)
NODE_S = np.cos(np.pi * (_J + 0.5) / NODES)[::-1]
CHECK_S = np.cos(np.pi * np.arange(1, NODES) / NODES)[::-1]
# values at the nodes -> Chebyshev coefficients (the discrete cosine transform)
_TO_COEF = (2.0 / NODES) * np.cos(np.outer(_J, np.pi * (_J + 0.5) / NODES))[:, ::-1]
_TO_COEF[0] *= 0.5
_GL_S, _GL_W = np.polynomial.legendre.leggauss(NODES)


def pieces(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steps of a run from its recorded output times ``t`` (every accepted step, both
    sides of each event at one time): (a, b, row) per step of positive length, with the
    recorded rows ``row`` (after the event at a) and ``row + 1`` (before the one at b)."""
    t = np.asarray(t, dtype=float)
    row = np.flatnonzero(np.diff(t) > 0)
    return t[row], t[row + 1], row


def sample_times(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The times to sample each step at: (steps, NODES) nodes and (steps, NODES - 1) check
    points, all strictly inside their steps where the step is wider than rounding."""
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    return mid[:, None] + half[:, None] * NODE_S, mid[:, None] + half[:, None] * CHECK_S


class DenseOutput:
    """Piecewise Chebyshev interpolants of named variables over the steps [a_i, b_i].

    ``coef[name]`` has shape (steps, NODES): piece i is sum_k coef[i, k] T_k(s) with
    s = (2 t - a_i - b_i) / (b_i - a_i). At an event time (the end of one step and the start
    of the next) a value is the one after the event; at the end of the run, the final one.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, coef: Mapping[str, np.ndarray],
                 ends: Mapping[str, np.ndarray] | None = None,
                 rates: Mapping[str, np.ndarray] | None = None):
        self.a, self.b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        self.coef = dict(coef)
        # name -> the interpolant of its rate along the flow (the model's own x' or
        # dh/dx f + ...), NaN on the pieces where it is not had: its extrema are its roots
        self.rates = dict(rates or {})
        # the run's own values at the ends of each piece (pieces, 2): at a step's end the
        # value is the solver's point itself, not its interpolant rounded
        self.ends = dict(ends or {})
        # name -> why the variable has no exact dense output (raised when it is read)
        self.refused: dict[str, str] = {}
        if not self.a.size:
            raise DenseOutputError("the run has no step of positive length: it has no dense "
                                   "output to read figures from")

    @classmethod
    def from_samples(cls, t_steps, rows: Mapping[str, np.ndarray], nodes: Mapping[str, np.ndarray],
                     checks: Mapping[str, np.ndarray], rtol: float,
                     exact: tuple[str, ...] = (),
                     rates: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
                     ) -> DenseOutput:
        """The interpolants from a run's recorded points (``rows[name]`` at ``t_steps``) and
        its dense output at :func:`sample_times` (``nodes[name]`` (steps, NODES) and
        ``checks[name]`` (steps, NODES - 1)). Every interpolant is checked against the check
        points and the recorded ends of its steps; ``exact`` names the states, which must
        agree to rounding (the rerun took the very same steps). ``rates[name]``: the
        model's rate of the variable at the same nodes and check points (see
        :meth:`extremum`); a piece whose rate is not finite, or whose rate interpolant
        departs from its check points, keeps no rate."""
        a, b, row = pieces(t_steps)
        coef, ends_of, refused = {}, {}, {}
        for name, v in nodes.items():
            v = np.asarray(v, dtype=float)
            c = _chebyshev(v)
            flat = np.ptp(v, axis=1) == 0  # a constant piece (a held input) stays exact
            c[flat] = 0.0
            c[flat, 0] = v[flat, 0]
            ends = np.stack([rows[name][row], rows[name][row + 1]], axis=1)
            want = np.concatenate([ends, np.asarray(checks[name], dtype=float)], axis=1)
            got = _eval_rows(c, np.r_[-1.0, 1.0, CHECK_S])
            scale = max(float(np.max(np.abs(want), initial=0.0)),
                        float(np.max(np.abs(v), initial=0.0)))
            frac = CHECK_FLOOR if name in exact else max(CHECK_FRACTION * rtol, CHECK_FLOOR)
            err = np.abs(got - want)
            bad = np.flatnonzero(~(err <= frac * scale + 1e-300).all(axis=1))
            if bad.size:
                i = bad[0]
                what = ("the rerun of the run did not take the same steps" if name in exact
                        else f"it varies too fast within a step for a degree-{NODES - 1} "
                             "interpolant")
                message = (
                    f"{name}: the dense output over the step [{a[i]:.10g}, {b[i]:.10g}] "
                    f"departs from the run by {err[i].max():.3g} (allowed {frac * scale:.3g}): "
                    f"{what}; no figure of it is exact to the run's tolerance (simulate with "
                    "a smaller max_step)")
                if name in exact:
                    raise DenseOutputError(message)
                refused[name] = message  # (the other variables' figures stand)
                continue
            coef[name] = c
            ends_of[name] = ends
        rate_of = {}
        for name, (rn, rc) in (rates or {}).items():
            if name not in coef:
                continue
            rn, rc = np.asarray(rn, dtype=float), np.asarray(rc, dtype=float)
            with np.errstate(invalid="ignore"):
                c = _chebyshev(np.nan_to_num(rn))
                err = np.abs(_eval_rows(c, CHECK_S) - rc)
                finite = np.isfinite(rn).all(axis=1) & np.isfinite(rc).all(axis=1)
                scale = max(float(np.max(np.abs(rn[finite]), initial=0.0)),
                            float(np.max(np.abs(rc[finite]), initial=0.0)))
                frac = max(CHECK_FRACTION * rtol, CHECK_FLOOR)
                good = finite & (err <= frac * scale + 1e-300).all(axis=1)
            if good.any():
                c[~good] = np.nan
                rate_of[name] = c
        out = cls(a, b, coef, ends_of, rate_of)
        out.refused = refused
        return out

    # ------------------------------------------------------------------ evaluation --
    @property
    def t0(self) -> float:
        return float(self.a[0])

    @property
    def t1(self) -> float:
        return float(self.b[-1])

    def _piece(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.a, t, side="right") - 1, 0, self.a.size - 1)

    def _coef(self, name: str) -> np.ndarray:
        if name in self.refused:
            raise DenseOutputError(self.refused[name])
        try:
            return self.coef[name]
        except KeyError:
            raise KeyError(f"{name!r} has no dense output; it has {', '.join(self.coef)}") \
                from None

    def at(self, name: str, t) -> np.ndarray:
        """``name`` at the times t (any shape, inside the run's span)."""
        t = np.asarray(t, dtype=float)
        if np.any((t < self.t0) | (t > self.t1)) or np.any(np.isnan(t)):
            bad = t[(t < self.t0) | (t > self.t1) | np.isnan(t)].ravel()[0]
            raise ModelError(f"t = {bad:g} lies outside the run's span [{self.t0:g}, "
                             f"{self.t1:g}]")
        flat = t.ravel()
        i = self._piece(flat)
        return self._values(name, i, self._s(i, flat)).reshape(t.shape)

    def _values(self, name: str, i: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Piece i[k] at s[k]; the run's own values at the pieces' ends."""
        v = _eval_rows(self._coef(name)[i], s, pointwise=True)
        ends = self.ends.get(name)
        if ends is not None:
            v = np.where(s == -1.0, ends[i, 0], np.where(s == 1.0, ends[i, 1], v))
        return v

    def _s(self, i, t):
        a, b = self.a[i], self.b[i]  # (exactly -1 at t = a and 1 at t = b)
        return np.clip(((t - a) - (b - t)) / (b - a), -1.0, 1.0)

    def _t(self, i, s):
        return 0.5 * (self.a[i] + self.b[i]) + 0.5 * (self.b[i] - self.a[i]) * s

    def _window(self, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pieces meeting [lo, hi], with each one's part of [-1, 1] inside it."""
        idx = np.flatnonzero((self.b > lo) & (self.a < hi))
        if not idx.size:  # (lo == hi, or a window of a single point)
            idx = self._piece(np.array([lo]))
        s_lo = np.maximum(self._s(idx, np.full(idx.size, lo)), -1.0)
        s_hi = np.minimum(self._s(idx, np.full(idx.size, hi)), 1.0)
        return idx, s_lo, s_hi

    # ------------------------------------------------------------------- figures --
    def crossings(self, name: str, level: float, lo: float | None = None,
                  hi: float | None = None, which: str = "all") -> np.ndarray:
        """Every time in [lo, hi] at which ``name`` equals ``level``, increasing (the real
        roots of each piece minus the level, polished by Newton's method); ``which``
        "first" or "last": only the first or last of them (none: an empty array), found
        from that end of the run on."""
        lo = self.t0 if lo is None else lo
        hi = self.t1 if hi is None else hi
        idx, s_lo, s_hi = self._window(lo, hi)
        c = self._coef(name)[idx].copy()
        c[:, 0] -= level
        # a piece whose range cannot hold the level (|p - c0| <= sum |c_k|) has no root
        maybe = np.abs(c[:, 0]) <= np.abs(c[:, 1:]).sum(axis=1) * (1 + 1e-12) + 1e-300
        todo = np.flatnonzero(maybe)
        if which == "last":
            todo = todo[::-1]
        found, size = [], 8 if which in ("first", "last") else todo.size
        for start in range(0, todo.size, max(size, 1)):  # (a few pieces at a time)
            part = todo[start:start + size]
            flat = part[~np.any(c[part], axis=1)]  # equal to the level: its start crosses
            part = part[np.any(c[part], axis=1)]
            k, r = _real_roots(c[part], s_lo[part], s_hi[part])
            found.append(np.r_[self._t(idx[flat], s_lo[flat]), self._t(idx[part[k]], r)])
            if which != "all" and found[-1].size:
                break
            size *= 4 if which != "all" else 1
        out = np.unique(np.concatenate(found)) if found else np.zeros(0)
        if which == "first":
            return out[:1]
        return out[-1:] if which == "last" else out

    def extremum(self, name: str, sign: float = 1.0, lo: float | None = None,
                 hi: float | None = None) -> tuple[float, float]:
        """(t, value) of the largest ``sign * name`` over [lo, hi] (sign -1: the smallest),
        the first time it is reached: among the ends of the pieces and the roots of their
        rates. A piece's rate is the interpolant of the model's own rate of the variable
        where the run gave it (``rates``), else the derivative of its value's interpolant:
        the model's rate is as exact as the run's states (an extremum's time is then exact
        to the rate's error over the curvature), the interpolant's derivative an order less
        (Dormand-Prince's quartic: the peak time of a step response 1e-8 off at rtol
        1e-10, against 1e-9 from the rate)."""
        lo = self.t0 if lo is None else lo
        hi = self.t1 if hi is None else hi
        idx, s_lo, s_hi = self._window(lo, hi)
        c = sign * self._coef(name)[idx]
        ends = sign * np.stack([self._values(name, idx, s_lo), self._values(name, idx, s_hi)],
                               axis=1)
        best = float(ends.max())
        # only pieces whose bound c0 + sum |c_k| reaches the best end value can beat it
        upper = c[:, 0] + np.abs(c[:, 1:]).sum(axis=1) * (1 + 1e-12)
        cand_t = [self._t(idx, s_lo), self._t(idx, s_hi)]
        cand_v = [ends[:, 0], ends[:, 1]]
        near = np.flatnonzero(upper >= best)
        if near.size:
            slope = C.chebder(c[near], axis=1)
            rate = self.rates.get(name)
            if rate is not None:  # (the rate's own roots, where the piece has it)
                own = np.isfinite(rate[idx[near], 0])
                slope = np.pad(slope, ((0, 0), (0, 1)))
                slope[own] = rate[idx[near][own]]
            k, r = _real_roots(slope, s_lo[near], s_hi[near])
            cand_t.append(self._t(idx[near[k]], r))
            cand_v.append(_eval_rows(c[near[k]], r, pointwise=True))
        ts, vs = np.concatenate(cand_t), np.concatenate(cand_v)
        top = vs.max()
        first = np.flatnonzero(vs >= top)
        k = first[np.argmin(ts[first])]
        return float(ts[k]), float(sign * vs[k])

    def integral(self, name: str, power: int = 1, lo: float | None = None,
                 hi: float | None = None) -> float:
        """int_lo^hi name(t)^power dt by Gauss-Legendre on each piece (exact for
        piece^power of degree up to 2 NODES - 1)."""
        lo = self.t0 if lo is None else lo
        hi = self.t1 if hi is None else hi
        idx, s_lo, s_hi = self._window(lo, hi)
        c = self._coef(name)[idx]
        # Gauss points on each piece's part [s_lo, s_hi] of [-1, 1]
        s = 0.5 * (s_lo + s_hi)[:, None] + 0.5 * (s_hi - s_lo)[:, None] * _GL_S
        v = _eval_rows(c, s) ** power
        dt = 0.25 * (self.b[idx] - self.a[idx]) * (s_hi - s_lo)
        return float(np.sum(dt * (v @ _GL_W)))


def _chebyshev(values: np.ndarray) -> np.ndarray:
    """The Chebyshev coefficients (pieces, NODES) of each piece's values at the nodes."""
    return np.einsum("pj,kj->pk", values, _TO_COEF)


def _real_roots(c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The real roots in [lo_k, hi_k] of the Chebyshev series c[k] (pieces, n), all pieces
    at once: (k, s) per root. Each piece's degree is that of its last coefficient above
    rounding (1e-14 of its largest); the roots are the eigenvalues of its colleague matrix
    (numpy's chebcompanion, stacked by degree), polished by three Newton steps on the
    series itself."""
    if not c.shape[0]:
        return np.zeros(0, dtype=int), np.zeros(0)
    big = np.abs(c) > 1e-14 * np.abs(c).max(axis=1, keepdims=True)
    deg = np.where(big.any(axis=1), c.shape[1] - 1 - np.argmax(big[:, ::-1], axis=1), 0)
    ks, ss = [], []
    for d in np.unique(deg[deg >= 1]):
        rows = np.flatnonzero(deg == d)
        cc = c[rows, :d + 1]
        if d == 1:
            r = (-cc[:, 0] / cc[:, 1])[:, None].astype(complex)
        else:
            base = C.chebcompanion(np.r_[np.zeros(d), 1.0])  # (the fixed part)
            scl = np.r_[1.0, np.full(d - 1, np.sqrt(0.5))]
            mat = np.broadcast_to(base, (rows.size, d, d)).copy()
            mat[:, :, -1] -= (cc[:, :-1] / cc[:, -1:]) * (scl / scl[-1]) * 0.5
            r = np.linalg.eigvals(mat)
        keep = (np.abs(r.imag) <= 1e-6) & (r.real >= lo[rows, None] - 1e-9) \
            & (r.real <= hi[rows, None] + 1e-9)
        k, j = np.nonzero(keep)
        ks.append(rows[k])
        ss.append(r[k, j].real)
    k, s = np.concatenate(ks or [np.zeros(0, dtype=int)]), np.concatenate(ss or [np.zeros(0)])
    dc = C.chebder(c, axis=1)
    for _ in range(3):  # Newton on the piece itself (quadratic convergence)
        d = _eval_rows(dc[k], s, pointwise=True)
        f = _eval_rows(c[k], s, pointwise=True)
        step = np.where(d != 0, f / np.where(d != 0, d, 1.0), 0.0)
        s = np.clip(s - step, lo[k], hi[k])
    return k, s


def _eval_rows(c: np.ndarray, s: np.ndarray, pointwise: bool = False) -> np.ndarray:
    """Clenshaw's recurrence for many pieces at once: c (pieces, N); s (M,) the same points
    for every piece -> (pieces, M), or (pieces, M) per piece; pointwise: s (pieces,), one
    point per piece -> (pieces,)."""
    s = np.asarray(s, dtype=float)
    if pointwise:
        cc = c
    else:
        if s.ndim == 1:
            s = np.broadcast_to(s, (c.shape[0], s.size))
        cc = c[:, None, :]
    b1 = np.zeros(s.shape)
    b2 = np.zeros(s.shape)
    for k in range(c.shape[-1] - 1, 0, -1):
        b1, b2 = 2.0 * s * b1 - b2 + cc[..., k], b1
    return s * b1 - b2 + cc[..., 0]


__all__ = ["DenseOutput", "DenseOutputError", "NODES", "pieces", "sample_times"]

"""Limit cycles of a loop with a describing function, by harmonic balance.

For the loop y = G(s) u, u = -n(y) (negative feedback of the
nonlinearity around a SISO linear part G), a limit cycle y ~ A sin(omega t) is predicted where

    G(j omega) N(A) = -1,   i.e.   G(j omega) = C(A) := -1/N(A),

the Nyquist locus of G meets the critical locus C. Its stability is Loeb's criterion
(Gelb & Vander Velde, ch. 2; Atherton, ch. 6): perturbing the amplitude, the characteristic
root s = j omega of 1 + G(s) N(A) moves by ds = -(dH/dA / dH/ds) dA with H = 1 + G N; the
cycle is stable when a larger amplitude decays (Re ds < 0 for dA > 0), which with
G = -1/N and dG(j omega)/d omega = j G'(j omega) reads

    Im( C'(A) / (dG(j omega)/d omega) ) > 0.

A describing-function prediction is approximate (it neglects the higher harmonics that the
linear part does not filter out). Seen against event-driven simulations (the tests): relay
feedback on K/(s(s+1)(s+2)) is 2.4% short in period and 4.7% low in first-harmonic
amplitude; saturation, relays with dead zone, backlash and quantizers on similar plants are
within 2% in period and 4% in amplitude; a relay with hysteresis on an integrator (a
triangle wave, poorly filtered) gets the amplitude exactly and the period pi^2/8 too long.
The describing functions themselves are :mod:`dynsim.analysis.describing`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..core.algebra import nonfinite_term
from ..core.errors import ModelError
from ..core.symbols import s as laplace_s
from .linear import LinearModel
from .nonlinearities import Nonlinearity, _nonlinearity, brentq

# A Loeb criterion value |Im(C' conj G_w)| below this fraction of |C'| |G_w| is a tangency
# within rounding of the derivatives (central differences, relative error ~1e-10): undecided.
_LOEB_TOL = 1e-6
# A limit cycle is accepted only when its balance residual |1 + G N| is below this.
_BALANCE_TOL = 1e-8


@dataclass(frozen=True)
class LimitCycle:
    """One predicted limit cycle: y(t) ~ amplitude sin(omega t) at the nonlinearity's input.

    ``stable`` is Loeb's criterion (None when the loci are tangent, so it cannot decide);
    ``N`` is N(amplitude) and ``G`` is G(j omega) = -1/N there.
    """

    amplitude: float
    omega: float
    period: float
    stable: bool | None
    N: complex
    G: complex
    note: str = ""

    def __str__(self):
        st = {True: "stable", False: "unstable", None: "stability undecided"}[self.stable]
        return (f"limit cycle: amplitude {self.amplitude:.6g}, omega {self.omega:.6g} rad/s, "
                f"period {self.period:.6g}, {st}" + (f" ({self.note})" if self.note else ""))


@dataclass(frozen=True)
class LimitCycles:
    """The limit cycles predicted by harmonic balance (a sequence of :class:`LimitCycle`,
    in increasing frequency, then amplitude); ``reason`` says why it is empty."""

    cycles: tuple = ()
    reason: str = ""
    nonlinearity: Nonlinearity | None = field(default=None, compare=False)

    def __len__(self):
        return len(self.cycles)

    def __iter__(self):
        return iter(self.cycles)

    def __getitem__(self, k):
        return self.cycles[k]

    def __str__(self):
        if not self.cycles:
            return f"no limit cycle predicted: {self.reason}"
        return "\n".join(str(c) for c in self.cycles)


def _siso(linear, input, output) -> tuple[list, list]:
    """The numerator and denominator coefficients (exact rationals, highest power first) of
    a SISO G(s), from a LinearModel or a rational expression in ds.s."""
    G, where = _loop_transfer(linear, input, output)
    return _coefficients(G, where)


def _loop_transfer(linear, input, output):
    """(G, how to name it in an error): the chosen entry of a numeric LinearModel's
    transfer function, or the given SISO expression."""
    if isinstance(linear, LinearModel):
        if not linear.is_numeric:
            names = ", ".join(p.name for p in linear.parameters)
            raise ModelError(f"limit_cycles needs numeric values for parameter(s) {names} of "
                             "the linear model: call .subs({...}) first")
        G = linear.transfer_function(input=input, output=output)
        if isinstance(G, sp.MatrixBase):
            raise ModelError(
                f"limit_cycles: the linear model is not SISO ({len(linear.input_names)} "
                f"input(s) {list(linear.input_names)}, {len(linear.output_names)} output(s) "
                f"{list(linear.output_names)}): pass input= and output= to choose the loop's "
                "input u and the output y that drives the nonlinearity")
        where = "the linear model's transfer function"
    else:
        if input is not None or output is not None:
            raise ModelError("limit_cycles: input= and output= choose an entry of a "
                             "LinearModel; a transfer function G(s) is SISO already")
        G = linear
        if isinstance(G, sp.MatrixBase):
            if G.shape != (1, 1):
                raise ModelError(f"limit_cycles: G is a {G.shape[0]}x{G.shape[1]} transfer "
                                 "matrix; the loop needs a SISO G(s) (one entry)")
            G = G[0, 0]
        try:
            G = sp.sympify(G)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"limit_cycles: G = {linear!r} is not a transfer function (a "
                             "rational expression in ds.s)") from exc
        where = f"G(s) = {G}"
    return G, where


def _coefficients(G, where: str) -> tuple[list, list]:
    """The coefficients of a proper rational G(s) with finite numeric coefficients, its
    floats read as exact rationals and its common factors cancelled exactly."""
    if not isinstance(G, sp.Expr):
        raise ModelError(f"limit_cycles: {where} is not an expression in ds.s")
    bad = nonfinite_term(G)
    if bad is not None:
        # SymPy folds the whole G to nan; "G is zero" or "no symbol s" would follow
        kind = "NaN" if bad is sp.nan else "an infinity"
        shown = "G(s)" if where.startswith("G(s)") else where
        raise ModelError(f"limit_cycles: {shown} holds {kind} (a coefficient such as "
                         "float('nan') or sp.oo): give finite coefficients")
    others = G.free_symbols - {laplace_s}
    if others:
        names = ", ".join(sorted(str(x) for x in others))
        hint = " (write G in dynsim's ds.s, not a new Symbol('s'))" if "s" in \
            {str(x) for x in others} else ": substitute numeric values"
        raise ModelError(f"limit_cycles: {where} has symbols other than ds.s: {names}{hint}")
    # floats read as the exact binary rationals they are, so that cancelling common
    # factors is exact arithmetic over Q (not a floating-point gcd)
    G = G.xreplace({f: sp.Rational(f) for f in G.atoms(sp.Float)})
    num, den = sp.fraction(sp.cancel(sp.together(G)))
    try:
        pn, pd = sp.Poly(num, laplace_s), sp.Poly(den, laplace_s)
    except sp.PolynomialError as exc:
        raise ModelError(f"limit_cycles: {where} is not a rational function of s (a time "
                         "delay or another transcendental term cannot be balanced here)") \
            from exc

    def exact(c):
        v = complex(sp.N(c, 30))
        if abs(v.imag) > 1e-14 * max(1.0, abs(v.real)):
            raise ModelError(f"limit_cycles: {where} has a complex coefficient {c}")
        return c if c.is_Rational else sp.Rational(v.real)
    nc, dc = [exact(c) for c in pn.all_coeffs()], [exact(c) for c in pd.all_coeffs()]
    if all(c == 0 for c in nc):
        raise ModelError(f"limit_cycles: {where} is zero: there is no loop")
    if pd.degree() == 0:
        raise ModelError(f"limit_cycles: {where} is a static gain: the loop has no dynamics, "
                         "so no oscillation frequency is defined")
    if pn.degree() > pd.degree():
        raise ModelError(f"limit_cycles: {where} is improper (numerator degree "
                         f"{pn.degree()} > denominator degree {pd.degree()}); harmonic "
                         "balance needs a proper, low-pass linear part")
    return nc, dc


def _eval(coeffs: list, z):
    return np.polyval(np.array([float(c) for c in coeffs]), z)


def limit_cycles(linear, kind, *, input=None, output=None, **params) -> LimitCycles:
    """Limit cycles of the loop y = G(s) u, u = -n(y) predicted by harmonic balance
    G(j omega) N(A) = -1, with their stability by Loeb's criterion (module docstring).

    ``linear`` is a SISO transfer function, a rational expression in ``ds.s`` with numeric
    coefficients, or a numeric :class:`~dynsim.LinearModel` (``input=``/``output=`` choose
    the loop's entry when it has several). ``kind`` and ``params`` name the nonlinearity as
    in :func:`describing_function`; it must be half-wave symmetric.

    How the balance is solved: when the critical locus C(A) = -1/N(A) lies on a horizontal
    line Im C = c (every real N, and the symmetric relay with hysteresis, c = -pi h/(4D)),
    the frequencies are the positive real roots of the polynomial
    Im[n(j w) d(-j w)] - c |d(j w)|^2 (G = n/d), isolated exactly over the rationals (no
    crossing is missed), and the amplitudes then solve Re C(A) = Re G(j w) in closed form or
    by bracketed root finding (the quantizer: per level, see :class:`Quantizer`). Otherwise
    (the relay with dead zone and hysteresis, backlash) the phase condition
    arg N(A) = arg(-1/G(j w)) gives A(w) (arg N increases with A) and the magnitude condition
    |G(j w) N(A(w))| = 1 is bracketed on a grid of 200 points per decade over 16 decades
    beyond the poles and zeros of G (two cycles within one grid step, 1.2% in frequency,
    would be missed: a known limit of this case).
    Every cycle returned satisfies |1 + G N| < 1e-8.

    Returns :class:`LimitCycles`: empty with a ``reason`` when the loci do not meet (no limit
    cycle is predicted). A band of frequencies that all balance (G(j w) real for every w) is
    an error: the loop then has a family of periodic orbits, not isolated limit cycles.
    """
    nl = _nonlinearity(kind, params)
    if not nl.symmetric:
        raise ModelError(f"limit_cycles: {nl!r} is not half-wave symmetric (high != -low or "
                         "off != -on), so its output has a DC component for a zero-mean sine; "
                         "the loop's balance then needs a dual-input (bias + sinusoid) "
                         "describing function, which is not provided")
    num, den = _siso(linear, input, output)
    if nl.locus_imag is not None:
        found, reason = _line_balance(nl, num, den)
    else:
        found, reason = _scan_balance(nl, num, den)
    out = []
    for w, A in found:
        Gw = complex(_eval(num, 1j * w) / _eval(den, 1j * w))
        Nw = nl.N_at(A)
        if not abs(1 + Gw * Nw) < _BALANCE_TOL * max(1.0, abs(Gw * Nw)):
            raise ModelError(f"limit_cycles: the balance at omega = {w}, A = {A} did not "
                             f"converge (|1 + G N| = {abs(1 + Gw * Nw):.3g}); this is a bug "
                             "or an ill-conditioned G: report it")
        stable, note = _loeb(nl, num, den, w, A)
        out.append(LimitCycle(A, w, 2 * math.pi / w, stable, Nw, Gw, note))
    out.sort(key=lambda c: (c.omega, c.amplitude))
    if not out and not reason:
        reason = "the Nyquist locus of G does not meet the critical locus -1/N(A)"
    return LimitCycles(tuple(out), "" if out else reason, nl)


def _line_balance(nl: Nonlinearity, num, den):
    """Frequencies where Im G(j w) = c (exact real-root isolation), then amplitudes."""
    w = sp.Symbol("w", real=True)
    c = sp.Rational(nl.locus_imag)
    n_j = sum(a * (sp.I * w) ** k for k, a in enumerate(reversed(num)))
    d_j = sum(a * (sp.I * w) ** k for k, a in enumerate(reversed(den)))
    cross = sp.expand(n_j * sp.conjugate(d_j))
    P = sp.Poly(sp.im(cross) - c * sp.expand(d_j * sp.conjugate(d_j)), w)
    if P.is_zero:
        raise ModelError("limit_cycles: Im G(j omega) equals the critical locus' imaginary "
                         f"part {float(c)} at every frequency (e.g. a double integrator), so "
                         "every frequency balances with its own amplitude: a family of "
                         "periodic orbits, not isolated limit cycles")
    found = []
    roots = []
    for factor, mult in P.sqf_list()[1]:
        for r in factor.real_roots():
            rv = float(sp.N(r, 30))
            if rv > 0:
                roots.append((rv, mult))
    if not roots:
        return [], ("the Nyquist locus of G never reaches the line Im = "
                    f"{float(c):.6g} of the critical locus -1/N(A) for omega > 0"
                    + (" (it never crosses the negative real axis)" if c == 0 else ""))
    for rv, _mult in sorted(roots):
        dv = _eval(den, 1j * rv)
        size = sum(abs(float(a)) * rv ** k for k, a in enumerate(reversed(den)))
        if abs(dv) <= 1e-12 * size:
            continue  # a pole of G on the imaginary axis: no finite balance there
        x = float(np.real(_eval(num, 1j * rv) / dv))
        for A in nl.amplitudes_at(x):
            found.append((rv, A))
    reason = "" if found else ("where the Nyquist locus of G reaches the line of the critical "
                               "locus -1/N(A), no amplitude gives N(A) = -1/G(j omega) (the "
                               "required gain is outside the range of N)")
    return found, reason


def _scan_balance(nl: Nonlinearity, num, den):
    """Balance for a critical locus that is not a line (the relay with dead zone and
    hysteresis, backlash). The phase condition arg N(A) = theta(w) := arg(-1/G(j w)) has
    one solution A(w) (closed form or bracketed) while theta(w) lies in N's phase range
    [phase_min, 0) (phase_min at A = floor; theta -> 0 as A -> infinity). The magnitude
    condition F(w) = |G(j w) N(A(w))| - 1 = 0 is bracketed on a log grid; each end of an
    interval where A(w) exists is located by brentq on theta(w) - bound and F takes its
    limit there (|G N(floor)| - 1 at phase_min, |G| |N_inf| - 1 as A -> infinity), so a
    root next to an end is kept."""
    grid = _frequency_grid(num, den)
    theta_min = nl.phase_min

    def G_of(w):
        return complex(_eval(num, 1j * w) / _eval(den, 1j * w))

    def theta(w):
        return float(np.angle(-1 / G_of(w)))

    def A_of(w):
        # clamped to the range: F is only evaluated inside it or at its located ends
        th = theta(w)
        return math.inf if th >= 0 else nl.amplitude_for_phase(max(th, theta_min))

    def F(w):
        A = A_of(w)
        return abs(G_of(w)) * abs(nl.N_inf if A == math.inf else nl.N_at(A)) - 1

    found = _sign_changes(_phase_segments(grid, theta, theta_min), F)
    found = [(w, A_of(w)) for w in found if A_of(w) != math.inf]
    reason = "" if found else ("the Nyquist locus of G does not meet the critical locus "
                               f"-1/N(A) of {nl!r} for omega in [{grid[0]:.3g}, "
                               f"{grid[-1]:.3g}] rad/s")
    return found, reason


def _frequency_grid(num, den) -> np.ndarray:
    """200 points per decade from 1e-8 times the smallest to 1e8 times the largest
    magnitude of G's poles and zeros (1 when it has none)."""
    mags = [abs(r) for r in np.concatenate([np.roots(np.array(num, dtype=float)),
                                            np.roots(np.array(den, dtype=float))])
            if abs(r) > 0]
    lo = min(mags) if mags else 1.0
    hi = max(mags) if mags else 1.0
    return np.geomspace(lo * 1e-8, hi * 1e8, int(200 * (16 + np.log10(hi / lo))) + 1)


def _phase_segments(grid, theta, theta_min: float) -> list[list[float]]:
    """The runs of grid points where theta(w) lies in N's phase range [theta_min, 0), each
    with its ends located by brentq where theta crosses 0 or theta_min."""
    ths = [theta(w) for w in grid]
    inside = [theta_min <= x < 0 for x in ths]
    segments, current = [], []
    for k, w in enumerate(grid):
        if inside[k]:
            current.append(w)
        if k + 1 < len(grid) and inside[k] != inside[k + 1]:
            a, b = ths[k], ths[k + 1]
            bound = 0.0 if min(a, b) < 0 <= max(a, b) else \
                theta_min if min(a, b) < theta_min <= max(a, b) else None
            if bound is not None:  # (else theta wrapped at +-pi, far from N's range)
                current.append(brentq(lambda z, bound=bound: theta(z) - bound, w,
                                      grid[k + 1], xtol=1e-15 * w,
                                      rtol=4 * np.finfo(float).eps))
            if inside[k]:
                segments.append(current)
                current = []
    if current:
        segments.append(current)
    return segments


def _sign_changes(segments, F) -> list[float]:
    """The roots of F on each segment: its zeros at the points, and brentq between
    neighbours where F changes sign."""
    found = []
    for seg in segments:
        vals = [F(w) for w in seg]
        for k in range(len(seg)):
            if vals[k] == 0:
                found.append(seg[k])
            elif k + 1 < len(seg) and vals[k] * vals[k + 1] < 0:
                found.append(brentq(F, seg[k], seg[k + 1], xtol=1e-15 * seg[k],
                                    rtol=4 * np.finfo(float).eps))
    return found


def _loeb(nl: Nonlinearity, num, den, w: float, A: float) -> tuple[bool | None, str]:
    """Loeb's criterion: stable iff Im(C'(A) conj(dG(j w)/dw)) > 0 (module docstring)."""
    z = 1j * w
    n, d = _eval(num, z), _eval(den, z)
    dn = np.polyval(np.polyder(np.array(num, dtype=float)), z) if len(num) > 1 else 0.0
    dd = np.polyval(np.polyder(np.array(den, dtype=float)), z) if len(den) > 1 else 0.0
    Gw = 1j * (dn * d - n * dd) / d ** 2
    dC = nl.locus_slope(A)
    q = (dC * np.conj(Gw)).imag
    if not abs(q) > _LOEB_TOL * abs(dC) * abs(Gw):
        return None, ("the Nyquist locus and the critical locus are tangent here: Loeb's "
                      "criterion cannot decide")
    return bool(q > 0), ""

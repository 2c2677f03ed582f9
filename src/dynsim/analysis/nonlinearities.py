"""The table of nonlinearities and their sinusoidal-input describing functions N(A):
relays (ideal, with hysteresis, with dead zone), saturation, dead zone, Coulomb friction,
the quantizer and backlash, each N(A) = (b1 + j a1)/A derived in its class from the
switching or break angles of the sine x = A sin(theta) (definition in
:mod:`dynsim.analysis.describing`), with the data harmonic balance uses: whether N is real
and half-wave symmetric, the critical locus -1/N(A) and the amplitudes where it meets a
value of G(j omega).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import sympy as sp

from ..core.errors import ModelError


def brentq(f, a, b, **options):
    """scipy.optimize.brentq, imported on first use (scipy.optimize costs 0.4 s at import
    and most users of dynsim never call a describing function)."""
    from scipy.optimize import brentq as scipy_brentq  # noqa: PLC0415 - start-up time

    return scipy_brentq(f, a, b, **options)


def _number(kind: str, name: str, value, *, positive=False, nonnegative=False) -> float:
    """A finite real parameter of a nonlinearity, or an error naming it."""
    ok = isinstance(value, int | float | np.integer | np.floating | sp.Number) \
        and not isinstance(value, bool)
    v = float(value) if ok else float("nan")
    if not (ok and math.isfinite(v)):
        raise ModelError(f"{kind}: {name} = {value!r} is not a finite real number; give a "
                         "numeric value")
    if positive and not v > 0:
        raise ModelError(f"{kind}: {name} = {value!r} must be positive")
    if nonnegative and not v >= 0:
        raise ModelError(f"{kind}: {name} = {value!r} must be zero or positive")
    return v


class Nonlinearity:
    """A nonlinearity n(x) with a sinusoidal-input describing function N(A).

    Subclasses give ``N_at(A)`` (one amplitude) and the data that :func:`limit_cycles` uses:
    ``real`` (N(A) is real for every A), ``symmetric`` (half-wave symmetric: the output for a
    zero-mean sine has no DC component, so a single-sinusoid balance is consistent),
    ``locus_imag`` (when the critical locus C(A) = -1/N(A) lies on the horizontal line
    Im C = locus_imag: the value, else None) and ``amplitudes_at(x)`` (the amplitudes A
    with Re C(A) = x on that line). A nonlinearity whose locus is not a line (locus_imag
    None) gives instead ``phase_min``, ``N_inf`` and ``amplitude_for_phase(theta)``: its
    arg N(A) must increase with A from phase_min at A = floor to 0 as A -> infinity.
    """

    kind = "nonlinearity"
    real = True
    symmetric = True
    locus_imag: float | None = 0.0
    floor = 0.0  # N(A) is smooth in A for A > floor (a break or switching threshold)
    # for a locus that is not a line: arg N(A) increases with A from phase_min (at A = floor)
    # to 0 (A -> infinity, where N -> N_inf); amplitude_for_phase inverts it
    phase_min = 0.0
    N_inf = 0.0

    def N(self, A):
        """N(A) at amplitude(s) A > 0: a complex number, or an array for an array A."""
        a = _amplitudes_arg(A, self.kind)
        out = np.array([self.N_at(float(v)) for v in a.ravel()], dtype=complex).reshape(a.shape)
        return complex(out) if np.ndim(A) == 0 else out

    __call__ = N

    def N_at(self, A: float) -> complex:  # pragma: no cover - abstract
        raise NotImplementedError

    def amplitudes_at(self, x: float) -> list[float]:
        """Real N: the amplitudes with N(A) = -1/x (x = Re G(j omega) < 0 at a crossover)."""
        if not x < 0:
            return []
        return self._amplitudes(-1.0 / x)

    def _amplitudes(self, target: float) -> list[float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def locus_slope(self, A: float) -> complex:
        """dC/dA of C(A) = -1/N(A), by central differences (one-sided at the floor, where
        N has a kink or a square-root edge); relative error about 1e-10 where N is smooth."""
        def C(a):
            return -1.0 / self.N_at(a)
        h = 1e-6 * A
        if A - h <= self.floor:
            return (C(A + h) - C(A)) / h
        return (C(A + h) - C(A - h)) / (2 * h)


def _amplitudes_arg(A, kind: str) -> np.ndarray:
    try:
        a = np.asarray(A, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{kind}: amplitude A = {A!r} is not a number or an array of "
                         "numbers") from exc
    if a.size == 0 or not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise ModelError(f"{kind}: amplitude A = {A!r} must be positive and finite (the "
                         "amplitude of the sine x = A sin(omega t) at the nonlinearity's "
                         "input)")
    return a


class Relay(Nonlinearity):
    """Two-level relay, with hysteresis when ``off < on`` (the semantics of ``ds.relay``).

    The output becomes ``high`` once x reaches ``on`` (rising) and ``low`` once x falls to
    ``off``; between the thresholds it holds. ``Relay(D)`` is the ideal relay D sign(x);
    ``Relay(D, hysteresis=h)`` switches to +D at x = h and to -D at x = -h. For
    x = A sin(theta) with A >= max(|on|, |off|) the switches are at theta1 = asin(on/A)
    (rising) and theta2 = pi - asin(off/A) (falling), so

        b1 = (high - low)/pi (cos theta1 - cos theta2),
        a1 = (high - low)/pi (sin theta2 - sin theta1),
        N(A) = (high - low)/(pi A) [sqrt(1 - (on/A)^2) + sqrt(1 - (off/A)^2) - j (on - off)/A];

    symmetric: N = 4D/(pi A) (sqrt(1 - (h/A)^2) - j h/A), ideal: 4D/(pi A) (Slotine & Li,
    sec. 5.2). Below the thresholds the relay never switches and N = 0. An asymmetric relay
    (high != -low or off != -on) also has a DC output; N is still its first harmonic, but
    :func:`limit_cycles` refuses it (a biased loop needs a dual-input describing function).
    The symmetric relay's critical locus is the half line
    C(A) = -(pi/(4D)) (sqrt(A^2 - h^2) + j h), A >= h.
    """

    kind = "relay"

    def __init__(self, D=None, hysteresis=None, *, high=None, low=None, on=None, off=None):
        general = any(v is not None for v in (high, low, on, off))
        if general and (D is not None or hysteresis is not None):
            raise ModelError("relay: give either D (and hysteresis) or high/low/on/off, not "
                             "both")
        if general:
            self.high = _number("relay", "high", 1.0 if high is None else high)
            self.low = _number("relay", "low", -1.0 if low is None else low)
            self.on = _number("relay", "on", 0.0 if on is None else on)
            self.off = _number("relay", "off", 0.0 if off is None else off)
        else:
            d = _number("relay", "D", 1.0 if D is None else D, positive=True)
            h = _number("relay", "hysteresis", 0.0 if hysteresis is None else hysteresis,
                        nonnegative=True)
            self.high, self.low, self.on, self.off = d, -d, h, -h
        if not self.high > self.low:
            raise ModelError(f"relay: high = {self.high} must exceed low = {self.low}")
        if self.off > self.on:
            raise ModelError(f"relay: off = {self.off} exceeds on = {self.on}; the relay "
                             "switches high at on and low at off, so off <= on (off < on is "
                             "hysteresis)")
        self.symmetric = self.high == -self.low and self.off == -self.on
        self.real = self.on == self.off
        self.floor = max(abs(self.on), abs(self.off))
        self.locus_imag = -math.pi * self.on / (2 * (self.high - self.low)) \
            if self.symmetric else None

    def __repr__(self):
        return (f"Relay(high={self.high}, low={self.low}, on={self.on}, off={self.off})")

    def N_at(self, A):
        if A < self.floor or A == 0:
            return 0j
        span = self.high - self.low
        return span / (math.pi * A) * (math.sqrt(1 - (self.on / A) ** 2)
                                        + math.sqrt(1 - (self.off / A) ** 2)
                                        - 1j * (self.on - self.off) / A)

    def amplitudes_at(self, x):
        # C(A) = -(pi/(4D)) (sqrt(A^2 - h^2) + j h): Re C = x  <=>  A = sqrt(h^2 + (4 D x/pi)^2)
        D, h = self.high, self.on
        if x > 0 or (x == 0 and h == 0):
            return []
        return [math.hypot(h, 4 * D * x / math.pi)]


class DeadZoneRelay(Nonlinearity):
    """Three-level relay: output D sign(x) once |x| reaches ``on``, 0 once |x| falls to
    ``off`` (0 <= off <= on; ``off`` defaults to ``on``, a relay with dead zone; off < on adds
    hysteresis). On each half wave the output is D from theta1 = asin(on/A) to
    theta2 = pi - asin(off/A), so for A >= on (half-wave symmetry, b1 = (2/pi) int_0^pi ...)

        N(A) = 2D/(pi A) [sqrt(1 - (on/A)^2) + sqrt(1 - (off/A)^2)] - j 2 D (on - off)/(pi A^2),

    and N = 0 for A < on (Gelb & Vander Velde, appendix table; Atherton, ch. 5). Without
    hysteresis N = 4D/(pi A) sqrt(1 - (on/A)^2) peaks at 2D/(pi on) at A = sqrt(2) on, so a
    crossover of G below that gain gives two amplitudes (the smaller unstable).
    """

    kind = "relay_dead_zone"

    def __init__(self, D=1.0, on=None, off=None):
        self.D = _number(self.kind, "D", D, positive=True)
        if on is None:
            raise ModelError("relay_dead_zone: give on, the |x| at which the output switches "
                             "on (the dead zone's half width)")
        self.on = _number(self.kind, "on", on, nonnegative=True)
        self.off = self.on if off is None else _number(self.kind, "off", off,
                                                       nonnegative=True)
        if self.off > self.on:
            raise ModelError(f"relay_dead_zone: off = {self.off} exceeds on = {self.on}; the "
                             "output switches on at |x| = on and off at |x| = off <= on")
        self.real = self.off == self.on
        self.floor = self.on
        self.locus_imag = 0.0 if self.real else None
        self.phase_min = float(np.angle(self.N_at(self.on))) if self.on > 0 else 0.0

    def __repr__(self):
        return f"DeadZoneRelay(D={self.D}, on={self.on}, off={self.off})"

    def N_at(self, A):
        if A < self.on:
            return 0j
        a, b = self.on / A, self.off / A
        return 2 * self.D / (math.pi * A) * (math.sqrt(1 - a * a) + math.sqrt(1 - b * b)) \
            - 2j * self.D * (self.on - self.off) / (math.pi * A * A)

    def _amplitudes(self, target):
        # u = (on/A)^2: N = (4D/(pi on)) sqrt(u (1 - u)) = target  <=>  u (1 - u) = c^2
        if self.on == 0:
            return [4 * self.D / (math.pi * target)]
        c = math.pi * self.on * target / (4 * self.D)
        disc = 1 - 4 * c * c
        if disc < 0:
            return []
        us = sorted({(1 + math.sqrt(disc)) / 2, (1 - math.sqrt(disc)) / 2}, reverse=True)
        return [self.on / math.sqrt(u) for u in us if u > 0]

    def amplitude_for_phase(self, theta: float) -> float | None:
        """Hysteresis: the A >= on with arg N(A) = theta, or None. arg N = -atan(Delta/S),
        S(A) = sqrt(A^2 - on^2) + sqrt(A^2 - off^2) increasing, Delta = on - off, and
        S(A) = S inverts to A^2 = on^2 + ((S^2 + off^2 - on^2)/(2 S))^2."""
        delta = self.on - self.off
        s0 = math.sqrt(self.on ** 2 - self.off ** 2)
        if not theta < 0:
            return None
        S = delta / math.tan(-theta) if theta > -math.pi / 2 else 0.0
        if S < s0 * (1 - 1e-12):
            return None
        S = max(S, s0)
        if S == 0:
            return self.on
        return math.sqrt(self.on ** 2 + ((S * S + self.off ** 2 - self.on ** 2) / (2 * S)) ** 2)


class Saturation(Nonlinearity):
    """Saturation y = clip(slope x, -limit, limit): linear up to the break delta = limit/slope.
    For A > delta the output is clipped beyond theta_b = asin(delta/A), and

        N(A) = (2 slope/pi) [asin(delta/A) + (delta/A) sqrt(1 - (delta/A)^2)],

    N = slope for A <= delta (Slotine & Li, sec. 5.2; Gelb & Vander Velde, appendix). N falls
    from slope to 0, so a crossover gain 1/|G| < slope gives one (stable) amplitude.
    """

    kind = "saturation"

    def __init__(self, limit=None, slope=1.0):
        if limit is None:
            raise ModelError("saturation: give limit, the output's bound |y| <= limit")
        self.limit = _number(self.kind, "limit", limit, positive=True)
        self.slope = _number(self.kind, "slope", slope, positive=True)
        self.floor = self.limit / self.slope

    def __repr__(self):
        return f"Saturation(limit={self.limit}, slope={self.slope})"

    def N_at(self, A):
        return complex(_saturation_gain(self.slope, self.floor, A))

    def _amplitudes(self, target):
        k, d = self.slope, self.floor
        if target > k * (1 - 1e-12):
            if target < k * (1 + 1e-12):
                raise ModelError(
                    "saturation: the crossover gain 1/|G| equals the slope, so every amplitude "
                    f"up to the break {d} balances (the linear loop is on its stability "
                    "boundary): a continuum, not an isolated limit cycle")
            return []
        # N(A) <= 4 k d/(pi A) (asin u + u sqrt(1-u^2) <= 2u) brackets the root above
        hi = max(2 * d, 4 * k * d / (math.pi * target))
        return [brentq(lambda a: _saturation_gain(k, d, a) - target, d, hi, xtol=1e-15 * hi,
                       rtol=4 * np.finfo(float).eps)]


def _saturation_gain(k: float, d: float, A: float) -> float:
    if A <= d:
        return k
    u = d / A
    return 2 * k / math.pi * (math.asin(u) + u * math.sqrt(1 - u * u))


class DeadZone(Nonlinearity):
    """Dead zone y = slope (x - delta sign x) for |x| > delta, 0 inside (Simulink's Dead
    Zone with symmetric bounds). It is slope x minus a saturation with the same break, so

        N(A) = slope [1 - (2/pi)(asin(delta/A) + (delta/A) sqrt(1 - (delta/A)^2))]

    for A > delta, 0 for A <= delta (Slotine & Li, sec. 5.2). N rises from 0 to slope.
    """

    kind = "dead_zone"

    def __init__(self, delta=None, slope=1.0):
        if delta is None:
            raise ModelError("dead_zone: give delta, the half width of the dead zone "
                             "(y = 0 for |x| <= delta)")
        self.delta = _number(self.kind, "delta", delta, positive=True)
        self.slope = _number(self.kind, "slope", slope, positive=True)
        self.floor = self.delta

    def __repr__(self):
        return f"DeadZone(delta={self.delta}, slope={self.slope})"

    def N_at(self, A):
        return complex(self.slope - _saturation_gain(self.slope, self.delta, A))

    def _amplitudes(self, target):
        k, d = self.slope, self.delta
        if target >= k:
            return []
        # N(A) >= k - 4 k d/(pi A) brackets the root below hi
        hi = max(2 * d, 4 * k * d / (math.pi * (k - target)))
        return [brentq(lambda a: k - _saturation_gain(k, d, a) - target, d, hi,
                       xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps)]


class CoulombFriction(Nonlinearity):
    """Coulomb (plus viscous) friction as a relay in velocity: F = Fc sign(v) + viscous v.
    The amplitude A is the amplitude of the *velocity* at the friction contact, and

        N(A) = 4 Fc/(pi A) + viscous

    (the ideal relay plus a linear gain). The velocity is assumed to pass through zero
    without sticking (a dwell at v = 0 is a higher-order effect the describing function
    ignores). For :func:`limit_cycles`, G is the transfer function from the friction force,
    entering the loop with a minus sign (u = -F), to the contact velocity.
    """

    kind = "coulomb_friction"

    def __init__(self, Fc=None, viscous=0.0):
        if Fc is None:
            raise ModelError("coulomb_friction: give Fc, the Coulomb friction force")
        self.Fc = _number(self.kind, "Fc", Fc, positive=True)
        self.viscous = _number(self.kind, "viscous", viscous, nonnegative=True)

    def __repr__(self):
        return f"CoulombFriction(Fc={self.Fc}, viscous={self.viscous})"

    def N_at(self, A):
        return complex(4 * self.Fc / (math.pi * A) + self.viscous)

    def _amplitudes(self, target):
        return [4 * self.Fc / (math.pi * (target - self.viscous))] \
            if target > self.viscous else []


class Quantizer(Nonlinearity):
    """Mid-tread quantizer y = step round(x/step) (Simulink's Quantizer). It is a sum of
    relays with dead zone, one per level: D = step, thresholds c_i = (i - 1/2) step, so

        N(A) = (4 step/(pi A)) sum_{i=1}^{m} sqrt(1 - (c_i/A)^2),   m = #{i: c_i <= A},

    (Gelb & Vander Velde, appendix). N = 0 below step/2 and tends to 1, oscillating, as A
    grows: the quantization error e = y - x has |e| <= step/2, so its harmonic bounds
    |N(A) - 1| <= 2 step/(pi A). For :func:`limit_cycles` the amplitude equation N(A) = t
    is solved on each interval c_m <= A < c_{m+1}: with u = A^2 it reads
    g(u) = sum_i sqrt(u - c_i^2) - (pi t/(4 step)) u = 0, g is concave there (at most two
    roots, either side of its maximum, found by bracketing), and the bound leaves no root
    beyond A = 2 step/(pi |t - 1|).
    """

    kind = "quantizer"
    max_intervals = 100_000  # beyond this many candidate intervals the answer is refused

    def __init__(self, step=None):
        if step is None:
            raise ModelError("quantizer: give step, the quantization interval")
        self.step = _number(self.kind, "step", step, positive=True)
        self.floor = self.step / 2

    def __repr__(self):
        return f"Quantizer(step={self.step})"

    def _levels(self, A):
        m = int(math.floor(A / self.step + 0.5))
        return (np.arange(1, m + 1) - 0.5) * self.step

    def N_at(self, A):
        c = self._levels(A) / A
        return complex(4 * self.step / (math.pi * A)
                       * np.sum(np.sqrt(np.clip(1 - c * c, 0, None))))

    def locus_slope(self, A):
        # analytic: N' = (4 q/pi) sum [1/(A r_i) - 2 r_i/A^3], r_i = sqrt(A^2 - c_i^2); the
        # kinks at the thresholds rule out differences that straddle one
        r = np.sqrt(np.clip(A * A - self._levels(A) ** 2, 0, None))
        with np.errstate(divide="ignore"):
            dN = 4 * self.step / math.pi * np.sum(1 / (A * r) - 2 * r / A ** 3)
        return complex(dN / self.N_at(A) ** 2)

    def _amplitudes(self, target):
        q = self.step
        if abs(target - 1) <= 1e-12:
            raise ModelError("quantizer: the crossover gain 1/|G| is 1 (within rounding), "
                             "where N(A) = 1 has infinitely many roots (N oscillates about 1 "
                             "for ever): no finite list of limit cycles")
        A_max = 2 * q / (math.pi * abs(target - 1))
        m_max = int(math.floor(A_max / q + 0.5))
        if m_max > self.max_intervals:
            raise ModelError(f"quantizer: the crossover gain 1/|G| = {target!r} is so close "
                             f"to 1 that each of about {m_max} quantization levels could hold "
                             "a limit cycle; refused as too many to list")
        k = math.pi * target / (4 * q)
        c2 = ((np.arange(1, m_max + 2) - 0.5) * q) ** 2
        out = []
        for m in range(1, m_max + 1):
            cs = c2[:m]

            def g(u, cs=cs):
                return float(np.sum(np.sqrt(np.clip(u - cs, 0, None)))) - k * u

            def dg(u, cs=cs):
                return float(np.sum(0.5 / np.sqrt(u - cs))) - k
            lo, hi = c2[m - 1], min(c2[m], A_max ** 2 * (1 + 1e-12))
            if hi <= lo:
                break
            # g' falls from +inf at lo: the maximum is where g' = 0, or at hi
            top = hi if dg(hi) >= 0 else brentq(dg, lo * (1 + 1e-15) + 1e-300, hi,
                                                xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps)
            gl, gt, gh = g(lo), g(top), g(hi)
            if gt <= 0:
                if gt == 0:
                    out.append(top)
                continue
            if gl < 0:
                out.append(brentq(g, lo, top, xtol=1e-15 * top, rtol=4 * np.finfo(float).eps))
            if gh < 0 and top < hi:
                out.append(brentq(g, top, hi, xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps))
        return sorted(math.sqrt(u) for u in out)


class Backlash(Nonlinearity):
    """Backlash (the play operator of ``ds.backlash(x, width)``), with an optional slope:
    the output slope (x - b) or slope (x + b), b = width/2, follows x once x has taken up
    the gap in either direction, and holds otherwise. For x = A sin(theta), A > b, the
    output holds at slope (A - b) from the top theta = pi/2 until x has fallen by 2b, at
    theta1 = pi - beta, beta = asin(1 - 2b/A), and follows x + b to the bottom; by
    half-wave symmetry (b1 = (2/pi) int_{pi/2}^{3 pi/2} y sin, likewise a1)

        N(A) = slope {1/2 + (1/pi) [beta + (1 - 2b/A) cos beta]}
               - j slope (4b/(pi A)) (1 - b/A),   cos beta = 2 sqrt((b/A)(1 - b/A)),

    and N = 0 for A <= b, where the output never moves (Slotine & Li, sec. 5.2; Gelb &
    Vander Velde, appendix). arg N rises from -pi/2 (A -> b) to 0 (A -> infinity, N -> slope),
    so the critical locus runs from -j infinity to -1/slope in the third quadrant.
    """

    kind = "backlash"
    real = False
    locus_imag = None
    phase_min = -math.pi / 2

    def __init__(self, width=None, slope=1.0):
        if width is None:
            raise ModelError("backlash: give width, the total play (the output follows the "
                             "input at a distance width/2)")
        self.width = _number(self.kind, "width", width, positive=True)
        self.slope = _number(self.kind, "slope", slope, positive=True)
        self.floor = self.width / 2
        self.N_inf = self.slope

    def __repr__(self):
        return f"Backlash(width={self.width}, slope={self.slope})"

    def N_at(self, A):
        b = self.floor
        if A <= b:
            return 0j
        r = b / A
        beta = math.asin(1 - 2 * r)
        re = 0.5 + (beta + (1 - 2 * r) * 2 * math.sqrt(r * (1 - r))) / math.pi
        return self.slope * complex(re, -4 * r * (1 - r) / math.pi)

    def amplitude_for_phase(self, theta: float) -> float | None:
        """The A > b with arg N(A) = theta in (-pi/2, 0), by bracketing (arg N increases
        with A; tests check it on a dense grid); A -> b at theta = -pi/2."""
        if not theta < 0:
            return None
        if theta <= -math.pi / 2:
            return self.floor if theta > -math.pi / 2 - 1e-12 else None
        b = self.floor

        def f(A):
            return float(np.angle(self.N_at(A))) - theta
        lo = b * (1 + 1e-12)
        if f(lo) >= 0:
            return lo
        # arg N ~ -(4b/(pi A)) for large A: 8b/(pi |theta|) is past the root; expand to be sure
        hi = max(2 * b, 8 * b / (math.pi * -theta))
        while f(hi) < 0:
            hi *= 2
        return brentq(f, lo, hi, xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps)


_KINDS = {"relay": Relay, "relay_dead_zone": DeadZoneRelay, "saturation": Saturation,
          "dead_zone": DeadZone, "coulomb_friction": CoulombFriction, "quantizer": Quantizer,
          "backlash": Backlash}


def _nonlinearity(kind, params: dict) -> Nonlinearity:
    if isinstance(kind, Nonlinearity):
        if params:
            raise ModelError(f"{kind!r} is already a nonlinearity with its parameters; "
                             f"drop the extra keywords {sorted(params)}")
        return kind
    if not isinstance(kind, str) or kind not in _KINDS:
        raise ModelError(f"unknown nonlinearity {kind!r}: the describing functions known are "
                         f"{', '.join(sorted(_KINDS))} (or a dynsim.analysis.describing "
                         "Nonlinearity object)")
    cls = _KINDS[kind]
    accepted = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ModelError(f"{kind}: unknown parameter(s) {', '.join(unknown)}; it takes "
                         f"{', '.join(accepted)}")
    return cls(**params)

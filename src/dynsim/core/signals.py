"""Input signals u(t) for simulation: steps, ramps, sines, pulses, measured tables, and sums,
products and scalings of them.

Each signal knows its breakpoints (the instants where it or its slope jumps), so the
integrator stops exactly there and restarts: a step at t = 1.0 is never smeared or missed.
Signals compile to C with their numbers passed at run time, so changing an amplitude does
not recompile the model. A plain Python callable ``f(t)`` is accepted too: a slower path
(one call back into Python per evaluation) with no breakpoints known.

Sides of an edge. A signal is right-continuous: at an edge it already has its new value
(``step(1, at=1)(1.0) == 1``). The compiled code decides every on/off question with ``ts``,
a time strictly inside the integrator's current segment between breakpoints, and uses
``t`` only for the smooth parts (a ramp's slope times t - at, a sine): the last stage of a
step that ends on an edge sees the left limit and the first stage after it the right
limit by construction. Outside the integrator (``sig(t)``, reported inputs) ts = t, and
the edges are computed by the same floating-point expressions as ``breakpoints``, so a
point exactly on an edge is on its new side in Python and C alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .errors import TooManyEdges

__all__ = ["Signal", "constant", "step", "ramp", "sine", "pulse", "table", "as_signal"]

#: More edges than this in one simulated span are refused: each edge ends a step, and the
#: breakpoint list alone would take minutes and gigabytes.
MAX_EDGES = 10_000_000


def _number(value, what: str, signal: str) -> float:
    """A finite float, or a ValueError naming the signal's argument."""
    if isinstance(value, str | bytes) or isinstance(value, complex):
        raise ValueError(f"{signal}: {what} must be a real number, not {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{signal}: {what} must be a real number, not {value!r}") from exc
    if not math.isfinite(out):
        raise ValueError(f"{signal}: {what} must be finite, not {out!r}")
    return out


class Signal:
    """An input signal: evaluate with ``sig(t)``, combine with +, -, * and scalars.

    ``piecewise_constant``: the signal is constant between its breakpoints (a constant,
    step or pulse and their sums and products), which the exact LTI response needs."""

    piecewise_constant = False

    def __call__(self, t):
        raise NotImplementedError

    def breakpoints(self, t0: float, t1: float) -> list[float]:
        """Instants in (t0, t1) where the signal or its derivative is discontinuous."""
        return []

    #: the Python function of t a callback signal calls (None: the signal compiles to C)
    callback: Callable[[float], float] | None = None

    def c_expression(self, params: list[float]) -> str:
        """The signal as a C expression in t (and ts, a time inside the current input
        segment, for its on/off decisions), for the compiled inputs function: each of its
        numbers is appended to ``params`` and read as sp[k], so that a run with other
        numbers but the same :meth:`structure` reuses the compiled model."""
        raise NotImplementedError

    def period_after(self, t0: float) -> float | None:
        """How the signal repeats for t >= t0: 0.0 when it is constant there, its period P
        when u(t + P) = u(t) for all t >= t0, math.inf when it does not repeat (a step
        after t0, a ramp), None when it cannot be told (a Python function). A sum or
        product answers for its parts: see :meth:`leaves`."""
        return None

    def leaves(self) -> list[Signal]:
        """The elementary signals this one is built of (itself, for those)."""
        return [self]

    def rate(self, t0: float = -math.inf, t1: float = math.inf) -> Signal:
        """The derivative u'(t) on [t0, t1] as a signal (the velocity of a prescribed
        displacement). Refused (ValueError) where u jumps inside the span, whose
        derivative is an impulse there, and for a Python function."""
        raise ValueError(f"{self!r}: its rate is not known")

    def structure(self) -> str:
        """What the compiled code depends on (the shape, not the numbers): part of the
        compiled model's cache key."""
        return type(self).__name__

    def __add__(self, other):
        return _Sum(self, as_signal(other))

    __radd__ = __add__

    def __sub__(self, other):
        return _Sum(self, _Product(constant(-1.0), as_signal(other)))

    def __rsub__(self, other):
        return _Sum(as_signal(other), _Product(constant(-1.0), self))

    def __neg__(self):
        return _Product(constant(-1.0), self)

    def __mul__(self, other):
        return _Product(self, as_signal(other))

    __rmul__ = __mul__


def _param(params: list[float], value: float) -> str:
    params.append(float(value))
    return f"sp[{len(params) - 1}]"


class constant(Signal):
    """u(t) = value."""

    piecewise_constant = True

    def __init__(self, value: float = 0.0):
        self.value = _number(value, "value", "constant")

    def __call__(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.value)

    def c_expression(self, params):
        return _param(params, self.value)

    def period_after(self, t0):
        return 0.0

    def rate(self, t0=-math.inf, t1=math.inf):
        return constant(0.0)

    def __repr__(self):
        return f"constant({self.value})"


class step(Signal):
    """u(t) = amplitude for t >= at, else 0."""

    piecewise_constant = True

    def __init__(self, amplitude: float = 1.0, at: float = 0.0):
        self.amplitude = _number(amplitude, "amplitude", "step")
        self.at = _number(at, "at", "step")

    def __call__(self, t):
        return np.where(np.asarray(t, dtype=float) >= self.at, self.amplitude, 0.0)

    def breakpoints(self, t0, t1):
        return [self.at] if t0 < self.at < t1 else []

    def period_after(self, t0):
        return 0.0 if self.at <= t0 or self.amplitude == 0 else math.inf

    def rate(self, t0=-math.inf, t1=math.inf):
        if self.amplitude == 0 or not t0 < self.at <= t1:
            return constant(0.0)
        raise ValueError(f"{self!r} jumps at t = {self.at:g}, where its rate is an impulse")

    def c_expression(self, params):
        return f"(ts >= {_param(params, self.at)} ? {_param(params, self.amplitude)} : 0.0)"

    def __repr__(self):
        return f"step({self.amplitude}, at={self.at})"


class ramp(Signal):
    """u(t) = slope (t - at) for t >= at, else 0."""

    def __init__(self, slope: float = 1.0, at: float = 0.0):
        self.slope, self.at = _number(slope, "slope", "ramp"), _number(at, "at", "ramp")

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t >= self.at, self.slope * (t - self.at), 0.0)

    def breakpoints(self, t0, t1):
        return [self.at] if t0 < self.at < t1 else []

    def period_after(self, t0):
        return 0.0 if self.slope == 0 else math.inf

    def rate(self, t0=-math.inf, t1=math.inf):
        return step(self.slope, at=self.at)  # (the ramp itself is continuous)

    def c_expression(self, params):
        a = _param(params, self.at)
        return f"(ts >= {a} ? {_param(params, self.slope)} * (t - {a}) : 0.0)"

    def __repr__(self):
        return f"ramp({self.slope}, at={self.at})"


class sine(Signal):
    """u(t) = amplitude sin(2 pi frequency t + phase); frequency in Hz, phase in radians."""

    def __init__(self, amplitude: float = 1.0, frequency: float = 1.0, phase: float = 0.0):
        self.amplitude = _number(amplitude, "amplitude", "sine")
        self.frequency = _number(frequency, "frequency", "sine")
        self.phase = _number(phase, "phase", "sine")

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)

    def period_after(self, t0):
        if self.amplitude == 0 or self.frequency == 0:
            return 0.0
        return 1.0 / abs(self.frequency)

    def rate(self, t0=-math.inf, t1=math.inf):
        w = 2 * math.pi * self.frequency
        return sine(self.amplitude * w, self.frequency, self.phase + math.pi / 2)

    def c_expression(self, params):
        a, f, ph = (_param(params, v) for v in (self.amplitude, self.frequency, self.phase))
        return f"({a} * sin(6.283185307179586 * {f} * t + {ph}))"

    def __repr__(self):
        return f"sine({self.amplitude}, frequency={self.frequency}, phase={self.phase})"


class pulse(Signal):
    """A square wave (PWM): amplitude for the first duty*period of each period from ``at``.

    Period k (k = 0, 1, ...) starts at at + k period and switches off at that start plus
    duty period; both edges are computed by those very expressions everywhere.
    """

    def __init__(self, amplitude: float = 1.0, period: float = 1.0, duty: float = 0.5,
                 at: float = 0.0):
        self.amplitude = _number(amplitude, "amplitude", "pulse")
        self.period = _number(period, "period", "pulse")
        self.duty = _number(duty, "duty", "pulse")
        self.at = _number(at, "at", "pulse")
        if self.period <= 0 or not 0 < self.duty < 1:
            raise ValueError(f"pulse needs period > 0 and 0 < duty < 1 (got {period}, {duty})")
        self.on_time = self.duty * self.period

    piecewise_constant = True

    def _start(self, t):
        """Start of the period that holds t (t >= at): at + k period <= t < at + (k+1) period."""
        k = np.floor((t - self.at) / self.period)
        start = self.at + k * self.period
        early = t < start  # floor rounded up: t is still in the period before
        late = t >= self.at + (k + 1) * self.period  # rounded down: t is in the next one
        k = np.where(early, k - 1, np.where(late, k + 1, k))
        return self.at + k * self.period

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        on = (t >= self.at) & (t < self._start(t) + self.on_time)
        return np.where(on, self.amplitude, 0.0)

    def edge_count(self, t0: float, t1: float) -> float:
        """About how many edges lie in (t0, t1), without listing them."""
        lo = max(t0, self.at)
        return 0.0 if t1 <= lo else 2.0 * (t1 - lo) / self.period + 2.0

    def breakpoints(self, t0, t1):
        count = self.edge_count(t0, t1)
        if count > MAX_EDGES:
            raise TooManyEdges(
                f"{self!r} has about {count:.3g} edges in [{t0:g}, {t1:g}], more than "
                f"{MAX_EDGES:,}: every edge ends an integration step. Use a longer period or a "
                "shorter span, or drive the model with the average duty*amplitude when its time "
                "constants are much longer than the period"
            )
        k0 = max(0, math.floor((t0 - self.at) / self.period) - 1)
        k1 = max(k0, math.ceil((t1 - self.at) / self.period) + 1)
        starts = self.at + np.arange(k0, k1 + 1, dtype=float) * self.period
        edges = np.stack([starts, starts + self.on_time], axis=1).ravel()
        return edges[(edges > t0) & (edges < t1)].tolist()

    def period_after(self, t0):
        if self.amplitude == 0:
            return 0.0
        return self.period if self.at <= t0 else math.inf  # (off until it starts)

    def rate(self, t0=-math.inf, t1=math.inf):
        edges = [] if self.amplitude == 0 else self.breakpoints(t0, t1)
        if not edges:
            return constant(0.0)
        raise ValueError(f"{self!r} jumps at t = {edges[0]:g}, where its rate is an impulse")

    def c_expression(self, params):
        at, per, on, amp = (_param(params, v) for v in
                            (self.at, self.period, self.on_time, self.amplitude))
        # the start of ts's period exactly as _start computes it (a GNU statement
        # expression: the generated code is compiled as gnu99). The products are rounded
        # on their own (volatile), as NumPy rounds them: a compiler contracting a + k*p
        # into one fused multiply-add would move an edge by an ulp off Python's.
        return (f"({{ double k_ = floor((ts - {at}) / {per});"
                f" volatile double p0_ = k_ * {per}, pm_ = (k_ - 1) * {per},"
                f" pp_ = (k_ + 1) * {per};"
                f" double s_ = {at} + p0_;"
                f" if (ts < s_) s_ = {at} + pm_; else if (ts >= {at} + pp_) s_ = {at} + pp_;"
                f" (ts >= {at} && ts < s_ + {on}) ? {amp} : 0.0; }})")

    def __repr__(self):
        return f"pulse({self.amplitude}, period={self.period}, duty={self.duty}, at={self.at})"


class table(Signal):
    """Piecewise-linear interpolation of measured (times, values); held constant outside."""

    def __init__(self, times: Sequence[float], values: Sequence[float]):
        try:
            self.times = np.asarray(times, dtype=float)
            self.values = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError("table needs two sequences of real numbers (times, values)") \
                from exc
        if self.times.ndim != 1 or self.times.shape != self.values.shape or self.times.size < 2:
            raise ValueError("table needs two 1-D sequences of the same length (at least 2)")
        for what, arr in (("times", self.times), ("values", self.values)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise ValueError(f"table {what}[{bad[0]}] is {arr[bad[0]]}: every entry must "
                                 "be a finite number")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("table times must increase strictly")

    def __call__(self, t):
        return np.interp(np.asarray(t, dtype=float), self.times, self.values)

    def breakpoints(self, t0, t1):
        return [float(b) for b in self.times if t0 < b < t1]

    def period_after(self, t0):
        held = np.all(self.values == self.values[0]) or t0 >= self.times[-1]
        return 0.0 if held else math.inf

    def rate(self, t0=-math.inf, t1=math.inf):
        """The slope of each segment, held from its first time to the next (a sum of
        steps: the interpolation is continuous, its slope jumps at the times), 0 outside."""
        slopes = np.diff(self.values) / np.diff(self.times)
        jumps = np.diff(np.concatenate([[0.0], slopes, [0.0]]))
        out: Signal = constant(0.0)
        for at, jump in zip(self.times, jumps, strict=True):
            if jump != 0:
                out = out + step(float(jump), at=float(at))
        return out

    def c_expression(self, params):
        start = len(params)
        params.extend(self.times.tolist())
        params.extend(self.values.tolist())
        n = self.times.size
        return f"dynsim_table(t, sp + {start}, sp + {start + n}, {n})"

    def structure(self):
        return f"table{self.times.size}"


class _Sum(Signal):
    def __init__(self, a: Signal, b: Signal):
        self.a, self.b = a, b
        self.piecewise_constant = a.piecewise_constant and b.piecewise_constant

    def __call__(self, t):
        return self.a(t) + self.b(t)

    def leaves(self):
        return self.a.leaves() + self.b.leaves()

    def breakpoints(self, t0, t1):
        return self.a.breakpoints(t0, t1) + self.b.breakpoints(t0, t1)

    def rate(self, t0=-math.inf, t1=math.inf):
        return self.a.rate(t0, t1) + self.b.rate(t0, t1)

    def c_expression(self, params):
        return f"({self.a.c_expression(params)} + {self.b.c_expression(params)})"

    def structure(self):
        return f"({self.a.structure()}+{self.b.structure()})"


class _Product(Signal):
    def __init__(self, a: Signal, b: Signal):
        self.a, self.b = a, b
        self.piecewise_constant = a.piecewise_constant and b.piecewise_constant

    def __call__(self, t):
        return self.a(t) * self.b(t)

    def leaves(self):
        return self.a.leaves() + self.b.leaves()

    def breakpoints(self, t0, t1):
        return self.a.breakpoints(t0, t1) + self.b.breakpoints(t0, t1)

    def rate(self, t0=-math.inf, t1=math.inf):
        return self.a.rate(t0, t1) * self.b + self.a * self.b.rate(t0, t1)

    def c_expression(self, params):
        return f"({self.a.c_expression(params)} * {self.b.c_expression(params)})"

    def structure(self):
        return f"({self.a.structure()}*{self.b.structure()})"


class _Callable(Signal):
    """A Python function of t: evaluated through a callback (the documented slower path)."""

    def __init__(self, fn: Callable[[float], float]):
        self.fn = fn
        self.callback = fn

    def __call__(self, t):
        return np.vectorize(lambda s: float(self.fn(float(s))))(np.asarray(t, dtype=float))

    def rate(self, t0=-math.inf, t1=math.inf):
        raise ValueError(f"the Python function {getattr(self.fn, '__name__', self.fn)!r} has "
                         "no known rate")

    def c_expression(self, params):  # (a callback slot in the compiled code instead)
        raise NotImplementedError


def as_signal(value) -> Signal:
    """A Signal from a number, a Signal or a Python callable of t."""
    if isinstance(value, Signal):
        return value
    if callable(value):
        return _Callable(value)
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{value!r} is not an input signal: use a number, a ds.signals signal "
            "(step, ramp, sine, pulse, table) or a function of t"
        ) from exc
    return constant(number)

"""Input signals u(t) for simulation: steps, ramps, sines, pulses, measured tables, and sums,
products and scalings of them.

Each signal knows its breakpoints (the instants where it or its slope jumps), so the
integrator stops exactly there and restarts: a step at t = 1.0 is never smeared or missed.
Signals compile to C with their numbers passed at run time, so changing an amplitude does
not recompile the model. A plain Python callable ``f(t)`` is accepted too: a slower path
(one call back into Python per evaluation) with no breakpoints known.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["Signal", "constant", "step", "ramp", "sine", "pulse", "table", "as_signal"]


class Signal:
    """An input signal: evaluate with ``sig(t)``, combine with +, -, * and scalars."""

    def __call__(self, t):
        raise NotImplementedError

    def breakpoints(self, t0: float, t1: float) -> list[float]:
        """Instants in (t0, t1) where the signal or its derivative is discontinuous."""
        return []

    def _c(self, params: list[float]) -> str:
        """A C expression in t; numbers are appended to ``params`` and read as sp[k]."""
        raise NotImplementedError

    def _structure(self) -> str:
        """What the compiled code depends on (the shape, not the numbers)."""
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

    def __init__(self, value: float = 0.0):
        self.value = float(value)

    def __call__(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.value)

    def _c(self, params):
        return _param(params, self.value)

    def __repr__(self):
        return f"constant({self.value})"


class step(Signal):
    """u(t) = amplitude for t >= at, else 0."""

    def __init__(self, amplitude: float = 1.0, at: float = 0.0):
        self.amplitude, self.at = float(amplitude), float(at)

    def __call__(self, t):
        return np.where(np.asarray(t, dtype=float) >= self.at, self.amplitude, 0.0)

    def breakpoints(self, t0, t1):
        return [self.at] if t0 < self.at < t1 else []

    def _c(self, params):
        return f"(t >= {_param(params, self.at)} ? {_param(params, self.amplitude)} : 0.0)"

    def __repr__(self):
        return f"step({self.amplitude}, at={self.at})"


class ramp(Signal):
    """u(t) = slope (t - at) for t >= at, else 0."""

    def __init__(self, slope: float = 1.0, at: float = 0.0):
        self.slope, self.at = float(slope), float(at)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t >= self.at, self.slope * (t - self.at), 0.0)

    def breakpoints(self, t0, t1):
        return [self.at] if t0 < self.at < t1 else []

    def _c(self, params):
        a = _param(params, self.at)
        return f"(t >= {a} ? {_param(params, self.slope)} * (t - {a}) : 0.0)"

    def __repr__(self):
        return f"ramp({self.slope}, at={self.at})"


class sine(Signal):
    """u(t) = amplitude sin(2 pi frequency t + phase); frequency in Hz, phase in radians."""

    def __init__(self, amplitude: float = 1.0, frequency: float = 1.0, phase: float = 0.0):
        self.amplitude = float(amplitude)
        self.frequency, self.phase = float(frequency), float(phase)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)

    def _c(self, params):
        a, f, ph = (_param(params, v) for v in (self.amplitude, self.frequency, self.phase))
        return f"({a} * sin(6.283185307179586 * {f} * t + {ph}))"

    def __repr__(self):
        return f"sine({self.amplitude}, frequency={self.frequency}, phase={self.phase})"


class pulse(Signal):
    """A square wave (PWM): amplitude for the first duty*period of each period from ``at``."""

    def __init__(self, amplitude: float = 1.0, period: float = 1.0, duty: float = 0.5,
                 at: float = 0.0):
        if period <= 0 or not 0 < duty < 1:
            raise ValueError(f"pulse needs period > 0 and 0 < duty < 1 (got {period}, {duty})")
        self.amplitude, self.period, self.duty, self.at = (float(v) for v in
                                                           (amplitude, period, duty, at))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        phase = np.mod(t - self.at, self.period)
        on = (t >= self.at) & (phase < self.duty * self.period)
        return np.where(on, self.amplitude, 0.0)

    def breakpoints(self, t0, t1):
        out = []
        k0 = max(0, math.floor((t0 - self.at) / self.period))
        k = k0
        while True:
            start = self.at + k * self.period
            if start >= t1:
                break
            for b in (start, start + self.duty * self.period):
                if t0 < b < t1:
                    out.append(b)
            k += 1
        return out

    def _c(self, params):
        at, per, duty, amp = (_param(params, v) for v in
                              (self.at, self.period, self.duty * self.period, self.amplitude))
        # floor-based phase, so that t exactly on an edge falls on the new side
        return (f"((t >= {at} && (t - {at}) - {per} * floor((t - {at}) / {per}) < {duty})"
                f" ? {amp} : 0.0)")

    def __repr__(self):
        return f"pulse({self.amplitude}, period={self.period}, duty={self.duty}, at={self.at})"


class table(Signal):
    """Piecewise-linear interpolation of measured (times, values); held constant outside."""

    def __init__(self, times: Sequence[float], values: Sequence[float]):
        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float)
        if self.times.ndim != 1 or self.times.shape != self.values.shape or self.times.size < 2:
            raise ValueError("table needs two 1-D sequences of the same length (at least 2)")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("table times must increase strictly")

    def __call__(self, t):
        return np.interp(np.asarray(t, dtype=float), self.times, self.values)

    def breakpoints(self, t0, t1):
        return [float(b) for b in self.times if t0 < b < t1]

    def _c(self, params):
        start = len(params)
        params.extend(self.times.tolist())
        params.extend(self.values.tolist())
        n = self.times.size
        return f"dynsim_table(t, sp + {start}, sp + {start + n}, {n})"

    def _structure(self):
        return f"table{self.times.size}"


class _Sum(Signal):
    def __init__(self, a: Signal, b: Signal):
        self.a, self.b = a, b

    def __call__(self, t):
        return self.a(t) + self.b(t)

    def breakpoints(self, t0, t1):
        return self.a.breakpoints(t0, t1) + self.b.breakpoints(t0, t1)

    def _c(self, params):
        return f"({self.a._c(params)} + {self.b._c(params)})"

    def _structure(self):
        return f"({self.a._structure()}+{self.b._structure()})"


class _Product(Signal):
    def __init__(self, a: Signal, b: Signal):
        self.a, self.b = a, b

    def __call__(self, t):
        return self.a(t) * self.b(t)

    def breakpoints(self, t0, t1):
        return self.a.breakpoints(t0, t1) + self.b.breakpoints(t0, t1)

    def _c(self, params):
        return f"({self.a._c(params)} * {self.b._c(params)})"

    def _structure(self):
        return f"({self.a._structure()}*{self.b._structure()})"


class _Callable(Signal):
    """A Python function of t: evaluated through a callback (the documented slower path)."""

    def __init__(self, fn: Callable[[float], float]):
        self.fn = fn

    def __call__(self, t):
        return np.vectorize(lambda s: float(self.fn(float(s))))(np.asarray(t, dtype=float))

    def _c(self, params):  # pragma: no cover - replaced by the callback slot in codegen
        raise NotImplementedError


def as_signal(value) -> Signal:
    """A Signal from a number, a Signal or a Python callable of t."""
    if isinstance(value, Signal):
        return value
    if callable(value):
        return _Callable(value)
    try:
        return constant(float(value))
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{value!r} is not an input signal: use a number, a ds.signals signal "
            "(step, ramp, sine, pulse, table) or a function of t"
        ) from exc

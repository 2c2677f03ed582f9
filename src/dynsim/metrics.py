"""Summary figures of simulated runs, for sweeps (:func:`dynsim.sweep.sweep`).

A metric reduces each member's run to one number. The built-in ones work on a whole batch at
once, as arrays of shape (members, times) on the sweep's output grid ``t_eval``:

- ``final(x)``: x(t_end);
- ``peak(x)``: max |x(t)| and ``peak_time(x)`` the first time it is reached;
- ``overshoot(x)``: 100 (max(s x) - |x_f|) / |x_f| in percent for s = sign(x_f), measured
  from x(t_step), and ``settling_time(x, settling=0.02)``: the first grid time after which
  |x / x_f - 1| < settling stays true, both as python-control's ``step_info`` defines them
  (checked against it in the tests), with x_f the final value;
- ``rms(x)``: sqrt(1/(t1 - t0) int x^2 dt), ``integral(x)``: int x dt, both by the
  trapezoidal rule on the grid (give a finer t_eval for more digits); the energy dissipated
  is ``integral`` of an output holding the dissipated power (2 D for a quadratic Rayleigh
  function, i R^2 for a resistor);
- any function of a :class:`dynsim.simulate.Trajectory` returning a number, called once per
  member (general, and slower).

Only ``final`` needs no grid: a sweep whose metrics are all final values integrates with
the two output times t0 and t_end, and keeps no trajectory in memory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .algebra import display_name
from .errors import ModelError


@dataclass(frozen=True)
class Metric:
    """One built-in metric of variable ``name`` (a state, output or input)."""

    kind: str
    name: str
    settling: float = 0.02
    t_step: float | None = None

    @property
    def needs_grid(self) -> bool:
        return self.kind != "final"

    def __str__(self) -> str:
        return f"{self.kind}({self.name})"

    def __call__(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The metric of each row of y (members, times) over the times t."""
        y = np.asarray(y, dtype=float)
        if self.kind == "final":
            return y[:, -1].copy()
        if self.kind == "peak":
            return np.abs(y).max(axis=1)
        if self.kind == "peak_time":
            return t[np.abs(y).argmax(axis=1)]
        if self.kind == "rms":
            return np.sqrt(np.trapezoid(y**2, t, axis=1) / (t[-1] - t[0]))
        if self.kind == "integral":
            return np.trapezoid(y, t, axis=1)
        if self.kind in ("overshoot", "settling_time"):
            return self._step(t, y)
        raise ModelError(f"unknown metric kind {self.kind!r}")  # pragma: no cover

    def _step(self, t, y):
        """python-control's step_info figures, member by member in one array pass."""
        keep = t >= (t[0] if self.t_step is None else self.t_step)
        tt, yy = t[keep], y[:, keep]
        yy = yy - yy[:, :1]
        yf = yy[:, -1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.kind == "overshoot":
                dy = (np.sign(yf) * yy).max(axis=1) - np.abs(yf[:, 0])
                out = np.where(dy > 0, np.abs(100.0 * dy / yf[:, 0]), 0.0)
            else:
                outside = np.abs(yy / yf - 1) >= self.settling
                last = np.where(outside.any(axis=1),
                                tt.size - 1 - outside[:, ::-1].argmax(axis=1), -1)
                settled = last + 1
                out = np.where(settled < tt.size, tt[np.minimum(settled, tt.size - 1)],
                               np.nan)
        return np.where(yf[:, 0] != 0, out, np.nan)


def final(name: str) -> Metric:
    """The value of ``name`` at the end of the run."""
    return Metric("final", _name(name))


def peak(name: str) -> Metric:
    """max |name(t)| over the output grid."""
    return Metric("peak", _name(name))


def peak_time(name: str) -> Metric:
    """The first grid time at which |name| is largest."""
    return Metric("peak_time", _name(name))


def overshoot(name: str, t_step: float | None = None) -> Metric:
    """The percent overshoot of a step response (python-control's definition), measured
    from the value at t_step (default t0) to the final value."""
    return Metric("overshoot", _name(name), t_step=t_step)


def settling_time(name: str, settling: float = 0.02, t_step: float | None = None) -> Metric:
    """The time after which |name - final| stays below ``settling`` |final - initial|."""
    if not 0 < settling < 1:
        raise ModelError(f"settling_time: settling = {settling!r} must be in (0, 1)")
    return Metric("settling_time", _name(name), settling=settling, t_step=t_step)


def rms(name: str) -> Metric:
    """The root mean square of ``name`` over the run (trapezoidal rule on the grid)."""
    return Metric("rms", _name(name))


def integral(name: str) -> Metric:
    """The integral of ``name`` over the run (trapezoidal rule), e.g. of an output holding
    the dissipated power: the energy dissipated."""
    return Metric("integral", _name(name))


def _name(name) -> str:
    return name if isinstance(name, str) else display_name(name)


MetricLike = Metric | Callable


__all__ = ["Metric", "final", "peak", "peak_time", "overshoot", "settling_time", "rms",
           "integral"]

"""Summary figures of simulated runs, for sweeps (:func:`dynsim.run.sweep.sweep`).

A metric reduces a run to one number. The built-in ones are read off the run's dense output
(:meth:`dynsim.run.simulate.Trajectory.dense`: the integrator's own interpolant over each step),
never off its output points, so that they are as exact as the run:

- ``final(x)``: x(t_end);
- ``peak(x)``: max |x(t)| over the run (the largest extremum of the interpolant), and
  ``peak_time(x)`` the first time it is reached;
- ``overshoot(x)``, ``rise_time(x, rise=(0.1, 0.9))`` and ``settling_time(x,
  settling=0.02)``: python-control's ``step_info`` figures of x as a step response from its
  value at t_step (default t0) to its final value (see :mod:`dynsim.analysis.response`:
  crossing times are roots of the interpolant, times are counted from t_step);
- ``rms(x)``: sqrt(1/(t1 - t0) int x^2 dt), ``integral(x)``: int x dt, by Gauss-Legendre
  quadrature on each step of the interpolant; the energy dissipated is ``integral`` of an
  output holding the dissipated power (2 D for a quadratic Rayleigh function, i R^2 for a
  resistor);
- any function of a :class:`dynsim.run.simulate.Trajectory` returning a number, called once per
  member (it gets the member's run at the sweep's t_eval, with its dense output).

A built-in metric is itself such a function: ``peak("x")(res)``. Only ``final`` needs no
dense output: a sweep whose metrics are all final values integrates with the two output
times t0 and t_end, and keeps no trajectory in memory. A sweep names a built-in metric
``<kind>_<variable>``, the variable's dots and other non-identifier characters made ``_``
(``final("plant.theta")`` is ``final_plant_theta``), or ``label=`` if given.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.algebra import display_name
from ..core.errors import ModelError

#: the kinds of built-in metric, in the order documented
KINDS = ("final", "peak", "peak_time", "overshoot", "rise_time", "settling_time", "rms",
         "integral")


@dataclass(frozen=True)
class Metric:
    """One built-in metric of variable ``name`` (a state, output or input); ``label``: the
    name a sweep gives its result (default ``<kind>_<variable>``, made an identifier)."""

    kind: str
    name: str
    settling: float = 0.02
    t_step: float | None = None
    rise: tuple[float, float] = (0.1, 0.9)
    label: str | None = None

    @property
    def needs_dense(self) -> bool:
        """Whether it is read off the dense output (all but ``final``)."""
        return self.kind != "final"

    @property
    def result_name(self) -> str:
        """The name of its result in a sweep's dataset: an identifier."""
        if self.label is not None:
            return self.label
        text = re.sub(r"\W", "_", f"{self.kind}_{self.name}")
        return re.sub(r"_+", "_", text).strip("_")

    def __str__(self) -> str:
        return f"{self.kind}({self.name})"

    def __call__(self, run) -> float:
        """The metric of one run (a :class:`dynsim.run.simulate.Trajectory`), from its dense
        output; a run without one raises DenseOutputError rather than read its points."""
        if not hasattr(run, "dense"):
            raise ModelError(f"the metric {self} takes a Trajectory (a simulated run), not "
                             f"{type(run).__name__}: its figures are read off the run's "
                             "dense output, never off sampled arrays")
        if self.kind == "final":  # the solver's own state at t_end, where it is a point
            t_end = run.__dict__.get("_t_end", run.t[-1])
            if run.t[-1] >= t_end:
                return float(run[self.name][-1])
            d = run.dense()  # (t_eval ended before t_end, or a terminal event stopped it)
            return float(d.at(self.name, min(t_end, d.t1)))
        d = run.dense()
        if self.kind == "peak":
            return max(abs(d.extremum(self.name, 1.0)[1]), abs(d.extremum(self.name, -1.0)[1]))
        if self.kind == "peak_time":
            hi, lo = d.extremum(self.name, 1.0), d.extremum(self.name, -1.0)
            if abs(hi[1]) == abs(lo[1]):
                return min(hi[0], lo[0])
            return hi[0] if abs(hi[1]) > abs(lo[1]) else lo[0]
        if self.kind == "rms":
            return float(np.sqrt(d.integral(self.name, 2) / (d.t1 - d.t0)))
        if self.kind == "integral":
            return d.integral(self.name, 1)
        key = {"overshoot": "Overshoot", "rise_time": "RiseTime",
               "settling_time": "SettlingTime"}[self.kind]
        try:
            info = run.step_info(self.name, t_step=self.t_step, settling=self.settling,
                                 rise=self.rise)
        except ModelError as exc:
            if "does not move" in str(exc):
                return float("nan")  # (no step to characterize: NaN, as before)
            raise
        return info[key]


def final(name, *, label: str | None = None) -> Metric:
    """The value of ``name`` at the end of the run."""
    return Metric("final", _name(name), label=_label(label))


def peak(name, *, label: str | None = None) -> Metric:
    """max |name(t)| over the run, the largest extremum of its dense output."""
    return Metric("peak", _name(name), label=_label(label))


def peak_time(name, *, label: str | None = None) -> Metric:
    """The first time at which |name| is largest (from the run's start)."""
    return Metric("peak_time", _name(name), label=_label(label))


def overshoot(name, t_step: float | None = None, *, label: str | None = None) -> Metric:
    """The percent overshoot of a step response (python-control's definition), measured
    from the value at t_step (default t0) to the final value."""
    return Metric("overshoot", _name(name), t_step=t_step, label=_label(label))


def rise_time(name, rise: tuple[float, float] = (0.1, 0.9), t_step: float | None = None, *,
              label: str | None = None) -> Metric:
    """The time from the first crossing of rise[0] to the first of rise[1] of the way from
    the value at t_step to the final value (python-control's RiseTime)."""
    lo, hi = (float(r) for r in rise)
    if not 0 <= lo < hi <= 1:
        raise ModelError(f"rise_time: rise = {rise!r} must be two fractions 0 <= lo < hi <= 1")
    return Metric("rise_time", _name(name), rise=(lo, hi), t_step=t_step, label=_label(label))


def settling_time(name, settling: float = 0.02, t_step: float | None = None, *,
                  label: str | None = None) -> Metric:
    """The time (from t_step) after which |name - final| stays below ``settling``
    |final - initial| (python-control's SettlingTime)."""
    if not 0 < settling < 1:
        raise ModelError(f"settling_time: settling = {settling!r} must be in (0, 1)")
    return Metric("settling_time", _name(name), settling=settling, t_step=t_step,
                  label=_label(label))


def rms(name, *, label: str | None = None) -> Metric:
    """The root mean square of ``name`` over the run (Gauss-Legendre on the dense output)."""
    return Metric("rms", _name(name), label=_label(label))


def integral(name, *, label: str | None = None) -> Metric:
    """The integral of ``name`` over the run (Gauss-Legendre on the dense output), e.g. of
    an output holding the dissipated power: the energy dissipated."""
    return Metric("integral", _name(name), label=_label(label))


def _name(name) -> str:
    return name if isinstance(name, str) else display_name(name)


def _label(label) -> str | None:
    if label is not None and not (isinstance(label, str) and label.isidentifier()):
        raise ModelError(f"a metric's label must be an identifier (it names the result in a "
                         f"sweep's dataset), not {label!r}")
    return label


MetricLike = Metric | Callable


__all__ = ["Metric", "final", "peak", "peak_time", "overshoot", "rise_time", "settling_time",
           "rms", "integral"]

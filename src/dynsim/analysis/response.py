"""Step-response characteristics of a simulated response, by python-control's definitions,
read exactly off the run's dense output (:class:`dynsim.numeric.dense.DenseOutput`).

A response y(t) to a step applied at t_step (default: the run's start) from the level
y0 = y(t_step) (or ``initial``) towards yf = y(t_end) (or ``final``) is characterized as
``control.step_info`` characterizes the deviation d(t) = y(t) - y0 of a step from rest,
with D = yf - y0 its final value and s = sign(D):

- ``RiseTime``: t_hi - t_lo, the first times with s (d - r D) >= 0 for r = rise[1], rise[0];
- ``SettlingTime``: the last time |d / D - 1| >= settling holds (0 if it never does, NaN
  if it still does at t_end), counted from t_step;
- ``Overshoot``: 100 (max s d - |D|) / |D| if positive, else 0; ``Undershoot``:
  100 |min s d| / |D| if min s d < 0, else 0 (percent);
- ``PeakTime``: the first time |d| is largest, from t_step; ``Peak``: |y| then;
- ``SettlingMin``, ``SettlingMax``: min and max of y from t_hi on (and of yf);
- ``SteadyStateValue``: yf; ``InitialValue``: y0.

Levels (Peak, SettlingMin/Max, SteadyStateValue, InitialValue) are the variable's own,
absolute values, and times count from the step: for a step from rest at 0 every figure is
python-control's (which reads them off its samples, so that its times are those of its
grid). Crossing times are roots and the peak a maximum of the integrator's interpolant,
exact to rounding of the run's own solution.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ModelError
from ..numeric.dense import DenseOutput


def step_info(dense: DenseOutput, name: str, final: float | None = None,
              initial: float | None = None, t_step: float | None = None,
              settling: float = 0.02, rise: tuple[float, float] = (0.1, 0.9)) -> dict:
    """The step-response figures of variable ``name`` of a run's dense output; see the
    module docstring. ``final`` defaults to the value at the run's end (python-control takes
    a system's DC gain: give it as ``final`` where the run has not fully settled),
    ``initial`` to the value at t_step."""
    if not 0 < settling < 1:
        raise ModelError(f"step_info: settling = {settling!r} must be in (0, 1)")
    r_lo, r_hi = (float(r) for r in rise)
    if not 0 <= r_lo < r_hi <= 1:
        raise ModelError(f"step_info: rise = {rise!r} must be two fractions 0 <= lo < hi <= 1")
    t0 = dense.t0 if t_step is None else float(t_step)
    t1 = dense.t1
    if not dense.t0 <= t0 < t1:
        raise ModelError(f"step_info: t_step = {t0:g} lies outside the run [{dense.t0:g}, "
                         f"{t1:g})")
    y0 = float(dense.at(name, t0)) if initial is None else float(initial)
    yf = float(dense.at(name, t1)) if final is None else float(final)
    D = yf - y0
    if not np.isfinite(yf) or D == 0:
        raise ModelError(f"step_info: the response does not move from {y0:g} (final value "
                         f"{yf:g}): no step response to characterize; give final= if it "
                         "has not settled")
    s = float(np.sign(D))

    def first_reaching(r: float) -> float:
        """The first time from t0 on with s (y - y0 - r D) >= 0, NaN if never."""
        level = y0 + r * D
        if s * (dense.at(name, t0) - level) >= 0:
            return t0
        hits = dense.crossings(name, level, t0, t1, which="first")
        return float(hits[0]) if hits.size else np.nan

    t_lo, t_hi = first_reaching(r_lo), first_reaching(r_hi)
    band = settling * abs(D)
    if abs(dense.at(name, t1) - yf) >= band:
        t_settle = np.nan
    else:
        ts = np.concatenate([dense.crossings(name, yf + band, t0, t1, which="last"),
                             dense.crossings(name, yf - band, t0, t1, which="last")])
        inside0 = abs(dense.at(name, t0) - yf) < band
        t_settle = float(ts.max()) - t0 if ts.size else (0.0 if inside0 else np.nan)
    t_max, y_max = dense.extremum(name, s, t0, t1)       # max of s y
    t_min, y_min = dense.extremum(name, -s, t0, t1)      # min of s y
    over = s * (y_max - y0) - abs(D)
    under = s * (y_min - y0)
    # the peak of |d|: the larger of the two extremes of d, the first if equal
    dev = [(abs(y_max - y0), -t_max, y_max), (abs(y_min - y0), -t_min, y_min)]
    _, neg_tp, y_peak = max(dev)
    if np.isfinite(t_hi):
        lo_y = dense.extremum(name, -1.0, t_hi, t1)[1]
        hi_y = dense.extremum(name, 1.0, t_hi, t1)[1]
        settle_min, settle_max = min(lo_y, yf), max(hi_y, yf)
    else:
        settle_min = settle_max = np.nan
    return {
        "RiseTime": float(t_hi - t_lo),
        "SettlingTime": float(t_settle),
        "SettlingMin": float(settle_min),
        "SettlingMax": float(settle_max),
        "Overshoot": float(100.0 * over / abs(D)) if over > 0 else 0.0,
        "Undershoot": float(-100.0 * under / abs(D)) if under < 0 else 0.0,
        "Peak": float(abs(y_peak)),
        "PeakTime": float(-neg_tp - t0),
        "SteadyStateValue": float(yf),
        "InitialValue": float(y0),
    }

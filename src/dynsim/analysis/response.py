"""Step-response characteristics of a simulated response, by python-control's definitions.

``step_info`` takes a response y(t) to a step applied at t_step from the level y_initial
and hands the deviation y - y_initial, from t_step on, to ``control.step_info``: rise time
between RiseTimeLimits of the final value, settling time to SettlingTimeThreshold of it,
overshoot and undershoot in percent, peak |y - y_initial| and its time, steady-state
value. As there (a step from rest), the levels are those of the deviation and the times
are counted from the step; ``InitialValue`` is y_initial. The quantities are read off the
samples given: a fine, even grid (``t_eval``) gives the figures python-control computes
from its own step response.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError


def step_info(t, y, final: float | None = None, initial: float | None = None,
              t_step: float | None = None, settling: float = 0.02,
              rise: tuple[float, float] = (0.1, 0.9)) -> dict:
    """The step-response figures of samples (t, y); see the module docstring. ``final``
    defaults to the last sample (python-control takes a system's DC gain: give it as
    ``final`` where the run has not fully settled), ``initial`` to the sample at t_step
    (default t[0])."""
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("step_info() needs python-control: pip install 'dynsim[control]'") \
            from exc
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape or t.size < 2:
        raise ModelError("step_info needs a response of at least two samples")
    t0 = t[0] if t_step is None else float(t_step)
    keep = t >= t0
    if keep.sum() < 2:
        raise ModelError(f"step_info: t_step = {t0:g} leaves fewer than two samples")
    tt, yy = t[keep] - t0, y[keep]
    y0 = yy[0] if initial is None else float(initial)
    yf = yy[-1] if final is None else float(final)
    if not np.isfinite(yf) or yf == y0:
        raise ModelError(f"step_info: the response does not move from {y0:g} (final value "
                         f"{yf:g}): no step response to characterize; give final= if it "
                         "has not settled")
    info = control.step_info(yy - y0, timepts=tt, final_output=yf - y0,
                             SettlingTimeThreshold=settling, RiseTimeLimits=rise)
    out = {k: float(v) for k, v in info.items()}
    out["InitialValue"] = float(y0)
    return out

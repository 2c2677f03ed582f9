"""The exact response of a linear time-invariant model E x' = J x + K u + f to
piecewise-constant inputs (``method="expm"``): from input edge to input edge by the action
of the matrix exponential (see :mod:`dynsim.numeric.lti`), with no code generation,
compilation, step size or tolerance; its checks, and the states, inputs and outputs
y = C x + D u + h at the output times.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from ..contract.model import assumption_rules
from ..core.errors import ModelError
from ..numeric import integrators, lti
from .compiled import _breaks
from .options import _span, _t_eval
from .values import _check_conditions, _params_values, _signals, _whose, _x0_values

# the exact response of a linear time-invariant model (see :mod:`dynsim.numeric.lti`)
EXACT = (integrators.EXACT[0], "exact")
# the output times of an exact response without t_eval: this many, evenly spaced
EXACT_POINTS = 1001


def _exact_response(model, t_span, x0, inputs, params, t_eval, events, max_steps,
                    t_start: float):
    """(t, xs, us, ys, stats, failure) of the exact response: the run's values checked
    (no events, one member, a linear time-invariant model, inputs constant between their
    edges); without t_eval at EXACT_POINTS evenly spaced times and at every input edge.
    ``failure`` is "" or why the response stopped (NaN or Inf)."""
    if events:
        raise ModelError("method='expm' takes no events (it steps from input edge to input "
                         f"edge, exactly){_whose(model)}: use method='auto' for a run with "
                         "events")
    t0, t1 = _span(t_span)
    te = _t_eval(t_eval, t0, t1)
    signals = _signals(model, inputs, (t0, t1))
    x_vals = _x0_values(model, x0)
    if any(np.ndim(v) for v in x_vals) or any(np.ndim(v) > 0
                                               for v in dict(params or {}).values()):
        raise ModelError("method='expm' runs one model at a time: give numbers in x0 and "
                         "params, or use method='auto' for a batch")
    try:
        lti.structure(model)
    except lti.NotLinear as exc:
        raise ModelError(f"method='expm' needs a linear time-invariant model, and {exc}: use "
                         "method='auto' (or 'Radau' for a stiff model)") from None
    for j, sig in signals.items():
        if not sig.piecewise_constant:
            raise ModelError(
                f"method='expm' holds each input constant between its edges, and the signal "
                f"for input {model.inputs[j].name} ({sig!r}) varies between them: give a "
                "constant, step or pulse (or their sums), or use method='auto'")
    names = SimpleNamespace(parameter_names=[p.name for p in model.parameters],
                            rules=[assumption_rules(p) for p in model.parameters])
    p_vals = _params_values(model, params, names)
    _check_conditions(model, names.parameter_names,
                      np.array([[p_vals[n] for n in names.parameter_names]]))
    table = model.table
    form = lti.form(model, {table.backend_of(p): p_vals[p.name] for p in model.parameters})
    breaks = _breaks(signals, t0, t1, max_steps)
    edges = np.r_[t0, breaks[np.isfinite(breaks)], t1]
    nu = len(model.inputs)

    def u_at(t):
        return np.array([float(signals[j](t)) for j in range(nu)])

    segments = [(a, b, u_at(0.5 * (a + b))) for a, b in zip(edges[:-1], edges[1:],
                                                             strict=True)]
    times = te if te is not None else np.unique(np.r_[np.linspace(t0, t1, EXACT_POINTS),
                                                      edges])
    xs, actions, failure = lti.response(form, np.array(x_vals, dtype=float), segments, times)
    t = times[:len(xs)]
    us = (np.column_stack([signals[j](t) for j in range(nu)]) if nu
          else np.zeros((len(t), 0)))
    ys = xs @ form.C.T.toarray() + us @ form.D.T.toarray() + form.h if len(form.h) \
        else np.zeros((len(t), 0))
    stats = {"steps": len(segments), "exponential_actions": actions, "rhs_evaluations": 0,
             "method": "expm", "integration_time": time.perf_counter() - t_start}
    return t, xs, us, ys, stats, failure

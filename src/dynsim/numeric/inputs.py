"""The inputs u(t) in C: each input's signal printed as an expression over the run-time
numbers sp (or a call back into Python), and those numbers laid out in the same order.
"""

from __future__ import annotations

import numpy as np

from ..core.signals import Signal


def _inputs_code(signals: dict, nu: int) -> str:
    """C for u(t); the numbers of each signal are laid out in sp in input order."""
    # ts: a time inside the current input segment, for the signals' on/off decisions
    lines = ["static void model_inputs(double t, double ts, const double *sp, double *u,"
             " input_cb_t cb) {",
             "    (void)t; (void)ts; (void)sp; (void)u; (void)cb;"]
    params: list[float] = []
    for j in range(nu):
        sig = signals.get(j)
        if isinstance(sig, Signal) and sig.callback is not None:
            lines.append(f"    u[{j}] = cb({j}, t);")
        elif isinstance(sig, Signal):
            lines.append(f"    u[{j}] = {sig.c_expression(params)};")
        else:
            lines.append(f"    u[{j}] = 0.0;")
    lines.append("}")
    return "\n".join(lines)


def signal_parameters(signals: dict, nu: int) -> np.ndarray:
    """The run-time numbers of the signals, in the layout ``_inputs_code`` printed."""
    params: list[float] = []
    for j in range(nu):
        sig = signals.get(j)
        if isinstance(sig, Signal) and sig.callback is None:
            sig.c_expression(params)
    return np.asarray(params if params else [0.0], dtype=float)


def signal_structure(signals: dict, nu: int) -> str:
    return ";".join(signals[j].structure() if j in signals else "0" for j in range(nu))

"""The checks of a fixed-step symplectic run (Gauss-Legendre of order 4 or 6, or
Stormer-Verlet for a separable model; csrc/solvers.c, dynsim_fixed): a finite positive
step, no events, switching surfaces or input edges (the steps are uniform), Verlet's
separability (q' depends on p alone and p' on q alone), and the count of its steps within
max_steps.
"""

from __future__ import annotations

import math

import numpy as np

from ..contract.model import refuse_sampled
from ..core.errors import ModelError
from .compiled import _breaks
from .options import Options, _real
from .values import _whose


def _fixed_step(model, name: str, step, events) -> float:
    """The run's step h, finite and positive, for a model the method can follow (no events,
    no sampled parts)."""
    if step is None:
        raise ModelError(f"method={name!r} takes a fixed step: give step= (e.g. a hundredth "
                         "of the fastest period)")
    h = _real(step, "step")
    if not (math.isfinite(h) and h > 0):
        raise ModelError(f"step must be a finite positive number, not {step!r}")
    if events:
        raise ModelError(f"method={name!r} has no event location: its steps are uniform"
                         f"{_whose(model)}; use an adaptive method for events")
    refuse_sampled(model, f"method={name!r}")
    return h


def _fixed_steps(model, name: str, scheme: int, h: float, prep, signals,
                 opts: Options) -> tuple[np.ndarray, int]:
    """(breaks, number of steps) of a run of step h over the span: the compiled model has
    no switching surfaces and the inputs no edges, Verlet's model is separable, and the
    steps are at most max_steps."""
    if prep.code.ng:
        raise ModelError(f"method={name!r} cannot follow switching surfaces (the model has "
                         f"{prep.code.ng} non-smooth terms): use an adaptive method")
    breaks = _breaks(signals, opts.t0, opts.t1, opts.max_steps)
    if np.isfinite(breaks).any():
        raise ModelError(f"method={name!r} does not stop at input edges: give inputs without "
                         "steps or pulses, or use an adaptive method")
    nx = len(model.states)
    if scheme == 2:
        _check_separable(model)
    n_steps = max(1, math.ceil((opts.t1 - opts.t0) / h - 1e-9))
    if n_steps > opts.max_steps:
        # the guard of every run; the count is known here, so it is said before the run,
        # with the memory the run would take
        kept = (f"recording {n_steps + 1:,} points x {nx} states, "
                f"{(n_steps + 1) * max(nx, 1) * 8 / 1e6:,.0f} MB" if opts.t_eval is None
                else f"keeping only the {len(opts.t_eval):,} t_eval points")
        raise ModelError(f"step = {h:g} over [{opts.t0:g}, {opts.t1:g}] takes {n_steps:,} "
                         f"steps, more than max_steps = {opts.max_steps:,}: pass "
                         f"max_steps={n_steps} to run them ({kept})")
    return breaks, n_steps


def _check_separable(model) -> None:
    """Stormer-Verlet's condition: E = I, and with x = (q, p) halves, q' depends on p
    alone and p' on q alone (and t, parameters, inputs)."""
    nx = len(model.states)
    unit = all(model.E[i].items() == [(i, 1)] for i in range(nx))
    half = nx // 2
    first, second = set(model.x[:half]), set(model.x[half:])
    ok = unit and nx % 2 == 0 and all(
        not (model.phi[i].free_symbols & first) for i in range(half)) and all(
        not (model.phi[i].free_symbols & second) for i in range(half, nx))
    if not ok:
        raise ModelError("method='verlet' needs a separable model: states (q, p) in two "
                         "halves with q' depending on p alone and p' on q alone (H = T(p) + "
                         "V(q), or a constant mass matrix); use method='gauss4' or 'gauss6'")

"""simulate() and simulate_batch(): compiled integration of a StateSpace, and Trajectory.

The model's C code (see numeric/codegen.py) is generated once per model, events and input
signal shapes, compiled once per distinct source (cached on disk), and the whole
integration loop runs in C: no Python call per step except for inputs given as Python
functions. The methods are listed once, in :mod:`dynsim.numeric.integrators` ("auto",
"RK45", "DOP853", "Radau"); how a run ended, in :mod:`dynsim.numeric.status`.

Options are validated once, into :class:`Options`, by the rules of SciPy's solve_ivp
(scipy/integrate/_ivp/common.py: validate_tol, validate_first_step, validate_max_step):
the same object drives a single run and a batch, so that neither drops an option.

Ctrl-C: the C loop polls a stop flag every step, which SIGINT sets (see _SigintWatch;
a batch's main thread waits for its workers and sets it on KeyboardInterrupt); the run
then returns what it computed, and simulate raises :class:`SimulationInterrupted` (a
KeyboardInterrupt and a SimulationError) whose ``result`` holds that trajectory.
"""

from __future__ import annotations

import ctypes
import functools
import math
import numbers
import os
import re
import signal
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import sympy as sp

from ..analysis.response import step_info
from ..contract.invariants import check_initial, drift_note
from ..contract.model import (
    assumption_rules,
    check_assumptions,
    contract_of,
    key_name,
    refuse_bool,
    refuse_sampled,
)
from ..contract.units import si_magnitude
from ..core.errors import ModelError, ParameterError, SimulationError, SimulationInterrupted
from ..core.events import Event, EventRecord
from ..core.printing import html_table
from ..core.progress import stage, track
from ..core.signals import MAX_EDGES, _Callable, as_signal
from ..core.symbols import Held, relevant_conditions, violated
from ..numeric import build, codegen, integrators, lti
from ..numeric.dense import NODES, DenseOutput, DenseOutputError, pieces, sample_times
from ..numeric.integrators import Integrator
from ..numeric.status import Status
from ..report.plots import plot_batch, plot_trajectory

#: rtol below this is raised to it, with a warning (SciPy's floor: 100 machine epsilons).
RTOL_FLOOR = 100 * np.finfo(float).eps
#: a run's dense output (Trajectory.dense) holds at most this many values (1.6 GiB)
MAX_DENSE_VALUES = 200_000_000
#: methods whose continuous output is of lower order than their steps (no exact figures)
COARSE_DENSE = ("gauss6", "symplectic")


class Trajectory:
    """A simulated response: ``t``, ``states`` (len(t) x nx), and lookup by name.

    ``res["theta"]`` or ``res[theta]`` is a state, ``res["x"]`` an output, ``res["tau"]`` an
    input; ``res.events`` lists event occurrences, ``res.switches`` the crossings of
    switching surfaces, ``res.stats`` the work done.
    """

    def __init__(self, t, states, state_names, states_sym, outputs, output_names, inputs,
                 input_names, events, switches, stats, status="ok", message=""):
        self.t = t
        self.states = states
        self.state_names = list(state_names)
        self._state_syms = list(states_sym)
        self._outputs = outputs
        self.output_names = list(output_names)
        self._inputs = inputs
        self.input_names = list(input_names)
        self.events = events
        self.switches = switches
        self.stats = stats
        self.status = status
        self.message = message
        # name -> unit text ("rad", "rad/s"), for labels; a model file's run fills it
        self.units: dict[str, str] = {}

    def _column(self, key):
        if isinstance(key, str):
            if key in self.state_names:
                return self.states[..., self.state_names.index(key)]
            if key in self.output_names:
                return self._outputs[..., self.output_names.index(key)]
            if key in self.input_names:
                return self._inputs[..., self.input_names.index(key)]
        else:
            key = sp.sympify(key)
            for k, s in enumerate(self._state_syms):
                if s == key:
                    return self.states[..., k]
            if isinstance(key, sp.Symbol) and key.name in self.input_names:
                return self._inputs[..., self.input_names.index(key.name)]
        names = ", ".join(self.state_names + [n for n in self.output_names
                                              if n not in self.state_names] + self.input_names)
        raise KeyError(f"{key!r} is not a state, output or input of this result; it has {names}")

    def __getitem__(self, key):
        return self._column(key)

    def to_pandas(self):
        """A DataFrame indexed by t with a column per state, output and input."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - optional dependency
            raise ImportError("to_pandas() needs pandas: pip install pandas") from exc
        cols = {n: self.states[:, k] for k, n in enumerate(self.state_names)}
        for k, n in enumerate(self.output_names):
            cols.setdefault(n, self._outputs[:, k])
        for k, n in enumerate(self.input_names):
            cols.setdefault(n, self._inputs[:, k])
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))

    def plot(self, *names, phase=None, ax=None, refine: bool = True, marks: bool = True,
             field: bool = False):
        """The named states, outputs or inputs against time (all states and outputs by
        default), or a phase portrait ``phase=(a, b)`` of two states, drawn from the dense
        output (see :mod:`dynsim.report.plots`); ``ax`` puts every curve on one axis;
        ``field`` adds the vector field of the run's model and its equilibria in view."""
        return plot_trajectory(self, *names, phase=phase, ax=ax, refine=refine, marks=marks,
                               field=field)

    def refined(self, points: int = 2000) -> Trajectory:
        """The same run on an even grid of ``points`` times plus its events' and switches'
        instants: the dense output of the very same steps (the run is rerun with
        t_eval, which does not change its steps). A run that had t_eval already, or that
        cannot be rerun (it failed), is returned as it is."""
        rerun = self.__dict__.get("_rerun")
        if rerun is None or self.__dict__.get("_grid") or len(self.t) < 2:
            return self
        memo = self.__dict__.setdefault("_refined", {})
        if points not in memo:
            t0, t1 = float(self.t[0]), float(self.t[-1])
            times = np.unique(np.r_[np.linspace(t0, t1, int(points)),
                                    [e.t for e in self.events], [s.t for s in self.switches],
                                    self.__dict__.get("_edges", [])])
            memo[points] = rerun(t_eval=times[(times >= t0) & (times <= t1)])
            memo[points].units = dict(self.units)
        return memo[points]

    def __getstate__(self):
        # the rerun holds the signals (a Python function of t need not pickle)
        return {k: v for k, v in self.__dict__.items()
                if k not in ("_rerun", "_refined", "_edges", "_rate", "_steps",
                             "_point_rates")}

    def dense(self) -> DenseOutput:
        """The run's continuous extension (see :mod:`dynsim.numeric.dense`): every state, output
        and input as the integrator's own interpolant over each of its steps, from one
        rerun of the run with those steps' Chebyshev nodes as t_eval (the steps do not
        depend on t_eval; the rerun must reproduce the recorded step ends to rounding). A
        run that had t_eval is first rerun without it, for its steps. Raises
        DenseOutputError where it cannot be had (a failed or unpickled run, a batch member
        without its rerun, an output that varies too fast within a step)."""
        cached = self.__dict__.get("_dense")
        if cached is not None:
            return cached
        rerun = self.__dict__.get("_rerun")
        if rerun is None:
            raise DenseOutputError(
                "this result has no dense output (a failed or interrupted run, an unpickled "
                "result or one made by hand): its figures would be read off the output "
                "points only; simulate it again for exact figures")
        method = str((getattr(rerun, "keywords", None) or {}).get("method", "")).lower()
        if method in COARSE_DENSE:
            raise DenseOutputError(
                f"method={method!r} continues its order-6 steps by a cubic Hermite "
                "interpolant (order 4), less exact than the steps: figures read off it would "
                "not be exact to the run; simulate with method='DOP853' (or 'gauss4') for them")
        steps = self if not self.__dict__.get("_grid") else self.__dict__.get("_steps")
        if steps is None:
            steps = self._steps = rerun()
        a, b, row = pieces(steps.t)
        if not a.size:
            raise DenseOutputError("the run has no step of positive length: no dense output")
        width = len(set(self.state_names + self.output_names + self.input_names))
        if a.size * (2 * NODES - 1) * max(width, 1) > MAX_DENSE_VALUES:
            raise DenseOutputError(
                f"the run has {a.size:,} steps of {width} variables: its dense output would "
                f"hold {a.size * (2 * NODES - 1) * width * 8 / 2**30:.1f} GiB; simulate a "
                "shorter span (or fewer outputs) for figures read off it")
        nodes, checks = sample_times(a, b)
        both = np.empty((a.size, 2 * NODES - 1))
        both[:, 0::2], both[:, 1::2] = nodes, checks
        # clipped into each step against rounding, so that the times stay increasing
        te = np.maximum.accumulate(np.clip(both, a[:, None], b[:, None]).ravel())
        at = rerun(t_eval=te)
        names = list(dict.fromkeys(self.state_names + self.output_names + self.input_names))
        vals = {n: np.asarray(at[n], dtype=float).reshape(a.size, 2 * NODES - 1)
                for n in names}
        rtol = float((getattr(rerun, "keywords", None) or {}).get("rtol") or 1e-6)
        # the model's own rates at the same points: the extrema's times (DenseOutput.extremum)
        point_rates = at.__dict__.get("_point_rates")
        rates = {} if point_rates is None else {
            n: (r.reshape(a.size, 2 * NODES - 1)[:, 0::2],
                r.reshape(a.size, 2 * NODES - 1)[:, 1::2])
            for n, r in point_rates().items() if r.size == te.size}
        out = DenseOutput.from_samples(
            steps.t, {n: np.asarray(steps[n], dtype=float) for n in names},
            {n: v[:, 0::2] for n, v in vals.items()}, {n: v[:, 1::2] for n, v in vals.items()},
            rtol, exact=tuple(self.state_names), rates=rates)
        self._dense = out
        return out

    def at(self, t, name=None):
        """The run at any time(s) t of its span, from its dense output (:meth:`dense`):
        ``res.at(300, "h2")`` is a number, ``res.at([1, 2], "h2")`` an array, and
        ``res.at(300)`` a dict of every state, output and input. At an event's time the
        value is the one after it."""
        d = self.dense()
        if name is not None:
            key = name if isinstance(name, str) else self._name_of(name)
            v = d.at(key, t)
            return float(v) if np.ndim(v) == 0 else v
        return {n: (float(v) if np.ndim(v) == 0 else v)
                for n in d.coef for v in [d.at(n, t)]}

    def _name_of(self, key) -> str:
        """The column name of a state, output or input given as a symbol or name."""
        key = sp.sympify(key)
        for k, s in enumerate(self._state_syms):
            if s == key:
                return self.state_names[k]
        if isinstance(key, sp.Symbol):
            return key.name
        raise KeyError(f"{key!r} is not a state, output or input of this result")

    def step_info(self, output, final: float | None = None, initial: float | None = None,
                  t_step: float | None = None, settling: float = 0.02,
                  rise: tuple[float, float] = (0.1, 0.9)) -> dict:
        """Rise time, settling time, overshoot, undershoot, peak and steady state of the
        state, output or input ``output`` as a step response, by python-control's
        definitions, read exactly off the run's dense output (see
        :func:`dynsim.analysis.response.step_info`): levels in the variable's own units,
        times from the step."""
        key = output if isinstance(output, str) else self._name_of(output)
        self[output]  # (a clear KeyError for an unknown name)
        memo = self.__dict__.setdefault("_step_infos", {})
        args = (key, final, initial, t_step, settling, tuple(rise))
        if args not in memo:
            memo[args] = step_info(self.dense(), key, final=final, initial=initial,
                                   t_step=t_step, settling=settling, rise=rise)
        return dict(memo[args])

    def __repr__(self) -> str:
        span = f"t in [{self.t[0]:g}, {self.t[-1]:g}]" if len(self.t) else "no times"
        return (f"<Trajectory {len(self.t)} points, {span}, "
                f"states {', '.join(self.state_names)}; {self.status}>")

    def _repr_html_(self) -> str:
        """A summary table: the span, the status, the work done, the variables."""
        span = f"[{self.t[0]:g}, {self.t[-1]:g}] s" if len(self.t) else "none"
        stats = self.stats
        rows = [("status", self.status + (f": {self.message}" if self.message else "")),
                ("time span", span), ("points", len(self.t)),
                ("method", stats.get("method", "")), ("steps", stats.get("steps", "")),
                ("states", ", ".join(self.state_names)),
                ("outputs", ", ".join(self.output_names)),
                ("inputs", ", ".join(self.input_names) or "none"),
                ("events", len(self.events)), ("switches", len(self.switches))]
        return html_table(["", "trajectory"], rows)


class BatchTrajectory:
    """Results of a batch: ``res[name]`` has shape (batch, len(t)).

    ``status[b]`` and ``messages[b]`` say how member b ended ("ok" and ""; else the reason,
    with the time and state, as simulate() would raise it); ``failed`` lists the indices
    of the members that did not reach t_end. Their rows hold NaN after the failure.
    """

    def __init__(self, t, states, state_names, states_sym, outputs, output_names, inputs,
                 input_names, status, stats, messages=None):
        self.t = t
        self.states = states
        self._inner = Trajectory(t, states, state_names, states_sym, outputs, output_names,
                                 inputs, input_names, [], [], stats)
        self.status = list(status)
        self.messages = list(messages) if messages is not None else [""] * len(self.status)
        self.failed = [b for b, m in enumerate(self.messages) if m]
        self.stats = stats
        self.units: dict[str, str] = {}  # name -> unit text, for the plots' labels

    def __getitem__(self, key):
        return self._inner[key]

    def __len__(self) -> int:
        return self.states.shape[0]

    def __getstate__(self):
        # the members' rerun holds the signals (a Python function of t need not pickle)
        return {k: v for k, v in self.__dict__.items() if k != "_rerun_member"}

    def __iter__(self):
        # __getitem__ takes names, so Python's fallback iteration would ask for res[0]
        raise TypeError("a BatchTrajectory is read by name: res['x'] is an array (members, "
                        "times); res.t the times, res.states (members, times, states)")

    def member(self, b: int) -> Trajectory:
        """Member b's run as a Trajectory (at the batch's times; no event list). Its dense
        output (:meth:`Trajectory.dense`, and the exact figures read off it) comes from
        the member run again alone, with the batch's options."""
        if not -len(self) <= b < len(self):
            raise IndexError(f"member {b} of a batch of {len(self)}")
        inner = self._inner
        out = Trajectory(self.t, self.states[b], inner.state_names, inner._state_syms,
                         inner._outputs[b], inner.output_names, inner._inputs[b],
                         inner.input_names, [], [], dict(self.stats), status=self.status[b],
                         message=self.messages[b])
        out.units = dict(self.units)
        rerun = self.__dict__.get("_rerun_member")
        if rerun is not None and not self.messages[b]:
            x0, params = (None if d is None else
                          {k: (np.asarray(v)[b] if np.ndim(v) else v) for k, v in d.items()}
                          for d in self._member_values)
            _rerunnable(out, functools.partial(rerun, x0=x0, params=params), self.t)
        return out

    def __repr__(self) -> str:
        return (f"<BatchTrajectory {len(self)} members x {len(self.t)} times, "
                f"{len(self.failed)} failed>")

    def plot(self, name, ax=None, quantiles=(0.05, 0.25, 0.5, 0.75, 0.95)):
        """``name`` over the batch as a fan: the median and quantile bands."""
        return plot_batch(self, name, ax=ax, quantiles=quantiles)


# -------------------------------------------------------------------------------- options --
@dataclass(frozen=True)
class Options:
    """The validated options of a run or a batch (one object for both)."""

    t0: float
    t1: float
    rtol: float
    atol: np.ndarray            # one tolerance per state
    method: Integrator
    t_eval: np.ndarray | None   # None: every accepted step
    max_steps: int
    first_step: float | None    # None: Hairer's starting-step rule
    max_step: float | None      # None: unbounded


def _real(value, what: str) -> float:
    """A real number (not NaN), or a ModelError that names ``what``."""
    if isinstance(value, str | bytes):
        raise ModelError(f"{what} must be a number, not the string {value!r}")
    if isinstance(value, bool | np.bool_):  # True is 1 to Python, never a time or tolerance
        raise ModelError(f"{what} must be a number, not {value!r}")
    if isinstance(value, complex) or np.iscomplexobj(value):
        raise ModelError(f"{what} must be a real number, not {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{what} must be a real number, not {value!r}") from exc
    if math.isnan(out):
        raise ModelError(f"{what} is NaN: give a number")
    return out


def _warn_nonfinite_outputs(t, xs, ys, names) -> None:
    """Outputs are never integrated, so an overflow there (exp(800)) cannot stop the run;
    it must not pass unseen either: warn, naming the output and the first time."""
    if ys.size == 0 or np.all(np.isfinite(ys)):
        return
    finite_states = np.all(np.isfinite(xs), axis=1) if xs.size else np.ones(len(t), bool)
    for k, name in enumerate(names):
        bad = np.flatnonzero(~np.isfinite(ys[:, k]) & finite_states)
        if bad.size:
            warnings.warn(f"output {name} is {ys[bad[0], k]} at t = {t[bad[0]]:.10g} (and at "
                          f"{bad.size - 1} later point(s)) while the states are finite: it "
                          "overflows or is undefined there", RuntimeWarning, stacklevel=5)


def _span(t_span) -> tuple[float, float]:
    """(t0, t_end) from t_end or a pair of numbers; both finite, t_end after t0."""
    if isinstance(t_span, str | bytes) or np.ndim(t_span) > 1:
        raise ModelError(f"t_span is t_end or (t0, t_end), as numbers; got {t_span!r}")
    if np.ndim(t_span) == 0:
        t0, t1 = 0.0, _real(t_span, "the end time t_end")
    else:
        if len(t_span) != 2:
            raise ModelError(f"t_span is t_end or (t0, t_end); got {len(t_span)} values")
        t0, t1 = _real(t_span[0], "the start time t0"), _real(t_span[1], "the end time t_end")
    if not math.isfinite(t0):
        raise ModelError(f"the start time t0 must be finite, not {t0}")
    if not math.isfinite(t1):
        raise ModelError(
            f"the end time t_end must be finite, not {t1}: a run to infinity never ends. "
            "Give a finite end time (a terminal event can stop the run earlier)"
        )
    if not t1 > t0:
        raise ModelError(f"the end time {t1} must come after the start time {t0}")
    return t0, t1


def _positive(value, what: str, allow_inf: bool = False) -> float | None:
    """None, or a positive number (SciPy's validate_first_step / validate_max_step)."""
    if value is None:
        return None
    v = _real(value, what)
    if not v > 0 or (math.isinf(v) and not allow_inf):
        raise ModelError(f"{what} must be a positive number or None, not {value!r}")
    return None if math.isinf(v) else v


def _dicts(model, x0, inputs, params) -> None:
    """x0, inputs and params are dicts keyed by the user's names (a list in state order,
    as solve_ivp takes, would silently depend on an order the user never stated)."""
    for what, value, keys in (("x0", x0, model.state_names),
                              ("inputs", inputs, [u.name for u in model.inputs]),
                              ("params", params, [p.name for p in model.parameters])):
        if value is None or isinstance(value, Mapping):
            continue
        try:
            items = None if isinstance(value, str) else [
                v.item() if isinstance(v, np.generic) else v for v in value]
        except TypeError:
            items = None
        if items and all(isinstance(v, Mapping) for v in items):
            # one dict per batch member: a batch takes one dict of arrays instead
            raise ModelError(
                f"{what} is a list of {len(items)} dicts; a batch takes one dict whose "
                f"values are arrays (one entry per member): write {what}={{"
                + ", ".join(f"{k!r}: [...]" for k in keys) + "}")
        example = ", ".join(
            f"{k!r}: {items[i]!r}" if items is not None and i < len(items)
            and len(items) == len(keys) else f"{k!r}: ..." for i, k in enumerate(keys))
        raise ModelError(
            f"{what} must be a dict keyed by name, not a {type(value).__name__}: "
            f"write {what}={{{example}}}")


def _state_keys(model, values: Mapping, what: str) -> dict[int, tuple[object, object]]:
    """State index -> (key, value) for a dict keyed by states; a state given twice (as the
    coordinate and by its name, say) is an error."""
    index = model.state_keys
    out: dict[int, tuple[object, object]] = {}
    for key, value in values.items():
        k = index.get(key) if not isinstance(key, str) or key in index else None
        if k is None:
            k = model.state_index(key, what)  # raises with the user's names
        if k in out:
            raise ModelError(
                f"{what} gives state {model.state_names[k]} twice (as {out[k][0]!r} and "
                f"{key!r}): give each state once"
            )
        out[k] = (key, value)
    return out


def _atol(model, atol) -> np.ndarray:
    """One absolute tolerance per state: a number, a dict by state (states not named keep
    1e-9) or a sequence of one per state; each finite and positive."""
    nx = len(model.states)
    names = model.state_names
    if isinstance(atol, Mapping):
        out = np.full(nx, 1e-9)
        for k, (_, v) in _state_keys(model, atol, "atol").items():
            out[k] = _real(v, f"atol for {names[k]}")
    elif np.ndim(atol) == 0:
        out = np.full(nx, _real(atol, "atol"))
    else:
        if isinstance(atol, str | bytes) or np.ndim(atol) != 1 or len(atol) != nx:
            raise ModelError(
                f"atol is a number, a dict by state or a sequence of {nx} values (one per "
                f"state {', '.join(names)}); got {atol!r}"
            )
        out = np.array([_real(v, f"atol for {n}") for v, n in zip(atol, names)])
    for k in range(nx):
        if not (math.isfinite(out[k]) and out[k] > 0):
            which = f" for {names[k]}" if np.ndim(atol) or isinstance(atol, Mapping) else ""
            raise ModelError(f"atol{which} must be a finite positive number, not {out[k]}")
    return np.ascontiguousarray(out if nx else np.ones(1))


def _t_eval(t_eval, t0: float, t1: float) -> np.ndarray | None:
    if t_eval is None:
        return None
    if isinstance(t_eval, str | bytes):
        raise ModelError(f"t_eval must be a sequence of times, not the string {t_eval!r}")
    arr = np.asarray(t_eval)
    if arr.dtype.kind not in "iuf":
        raise ModelError(f"t_eval must hold real numbers (times); got {t_eval!r}")
    arr = np.ascontiguousarray(arr, dtype=float).reshape(-1) if arr.ndim == 0 else arr
    if arr.ndim != 1:
        raise ModelError(f"t_eval must be a 1-D sequence of times, not of shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=float)
    bad = np.flatnonzero(np.isnan(arr))
    if bad.size:
        raise ModelError(f"t_eval[{bad[0]}] is NaN: every time must be a number")
    out = np.flatnonzero((arr < t0) | (arr > t1))
    if out.size:
        raise ModelError(f"t_eval[{out[0]}] = {arr[out[0]]:g} lies outside the time span "
                         f"[{t0:g}, {t1:g}]")
    down = np.flatnonzero(np.diff(arr) < 0)
    if down.size:
        k = down[0]
        raise ModelError(f"t_eval must be increasing: t_eval[{k + 1}] = {arr[k + 1]:g} comes "
                         f"after t_eval[{k}] = {arr[k]:g}")
    return arr


def _options(model, t_span, rtol, atol, method, t_eval, max_steps, first_step,
             max_step) -> Options:
    """Validate every option once, in the user's terms."""
    t0, t1 = _span(t_span)
    r = _real(rtol, "rtol")
    if not (math.isfinite(r) and r > 0):
        raise ModelError(f"rtol must be a finite positive number, not {rtol!r}")
    if r < RTOL_FLOOR:
        warnings.warn(f"rtol = {r:g} is below 100 machine epsilons; using {RTOL_FLOOR:.3g}",
                      stacklevel=3)
        r = RTOL_FLOOR
    if isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Real) \
            or not float(max_steps).is_integer() or max_steps < 1:
        raise ModelError(f"max_steps must be a positive whole number, not {max_steps!r}")
    hmax = _positive(max_step, "max_step", allow_inf=True)
    if hmax is not None and (t1 - t0) / hmax > max_steps:
        raise ModelError(
            f"max_step = {hmax:g} needs at least {(t1 - t0) / hmax:.3g} steps over the span "
            f"[{t0:g}, {t1:g}], more than max_steps = {int(max_steps)}: raise max_step (or "
            "max_steps)"
        )
    return Options(t0=t0, t1=t1, rtol=r, atol=_atol(model, atol),
                   method=integrators.get(method), t_eval=_t_eval(t_eval, t0, t1),
                   max_steps=int(max_steps),
                   first_step=_positive(first_step, "first_step"), max_step=hmax)


# -------------------------------------------------------------------------------- set-up --
class _Prepared:
    """Everything fixed by (model, events, signal shapes): compiled code and the layout."""

    def __init__(self, model, events, signals, jacobian: bool = True):
        t0 = time.perf_counter()
        with stage(f"C generation for {len(model.states)} states"):
            self.code = codegen.generate(model, events, signals, jacobian=jacobian)
        self.lib, self.cached = build.load(self.code.source, self.code.jacobian_source,
                                           self.code.abi, self.code.equations_source)
        self.parameter_names = [p.name for p in self.code.parameters]
        self.rules = [assumption_rules(p) for p in self.code.parameters]
        # the size of the mass-matrix block E_BB (0: x' = phi explicitly)
        self.mass_block = int(re.search(r"#define NB (\d+)", self.code.source).group(1))
        self.compile_time = time.perf_counter() - t0


def _prepared(model, events, signals, jacobian: bool = True) -> _Prepared:
    """The compiled model; with ``jacobian=False`` (an explicit method) a model of
    ``codegen.LAZY_JACOBIAN_STATES`` states or more gets a library without the analytic
    Jacobian, unless one with it is already at hand (a smaller model's Jacobian costs
    little, and one library then serves every method)."""
    key = (tuple(ev.key() for ev in events),
           codegen.signal_structure(signals, len(model.inputs)))
    memo = model.cache.setdefault("compiled", {})
    full = (jacobian or len(model.states) < codegen.LAZY_JACOBIAN_STATES
            or (*key, True) in memo)
    key = (*key, full)
    if key not in memo:
        memo[key] = _Prepared(model, events, signals, jacobian=full)
    return memo[key]


def _events(model, events) -> list[Event]:
    """The model's own events (ImplicitModel.events) and the run's (a list, or one Event
    alone), their reset keys checked."""
    own = list(model.events)
    if events is None:
        events = []
    if isinstance(events, Event):
        events = [events]
    events = own + [ev for ev in events if ev not in own]  # (a rerun passes them again)
    for ev in events:
        if not isinstance(ev, Event):
            raise ModelError(f"events must be ds.Event objects; got {ev!r}")
        for key in (ev.reset or {}):
            if isinstance(key, sp.Symbol) and key.name in model.state_names \
                    and key not in model.states:
                k = model.state_names.index(key.name)
                raise ModelError(
                    f"the reset of event {ev.label} is keyed by a new symbol {key.name}, not by "
                    f"the state {key.name} (which is {model.states[k]}): key it by the state "
                    f"itself or by its name as a string, '{key.name}'"
                )
    return events


def _whose(model) -> str:
    """', and the model carries events of its own (...)' where it does."""
    own = list(model.events)
    return (f", and the model carries events of its own ({', '.join(e.label for e in own)})"
            if own else "")


def _signals(model, inputs, span: tuple[float, float] = (-math.inf, math.inf)) -> dict:
    """Input index -> Signal. An input named "<u>_dot" that is not given, beside an input
    u that is, is u's rate (``Signal.rate`` over the span): the velocity of a prescribed
    displacement (``ds.Displacement``'s default velocity input)."""
    inputs = dict(inputs or {})
    out = {}
    for key, value in inputs.items():
        j = model.input_index(key)
        name = model.inputs[j].name
        if j in out:
            raise ModelError(f"inputs gives input {name} twice: give it once")
        try:
            out[j] = as_signal(value)
        except (TypeError, ValueError) as exc:  # name the input: "constant: ... not nan"
            raise type(exc)(f"the signal for input {name}: {exc}") from exc
    index = {u.name: j for j, u in enumerate(model.inputs)}
    for j, u in enumerate(model.inputs):
        base = index.get(u.name[:-4]) if u.name.endswith("_dot") else None
        if j in out or base not in out:
            continue
        try:
            out[j] = out[base].rate(*span)
        except ValueError as exc:
            raise ModelError(
                f"input {u.name} is the rate of {u.name[:-4]}, and {exc}: give "
                f"{u.name[:-4]} without jumps (a ramp, a sine, a table) or {u.name} a "
                "signal of its own") from exc
    missing = [u.name for j, u in enumerate(model.inputs) if j not in out]
    if missing:
        raise ModelError(
            f"inputs= gives no signal for {', '.join(missing)}: pass one for each input "
            f"(0 for none), e.g. inputs={{{missing[0]}: ds.signals.step(1.0, at=0.5)}}"
        )
    return out


def _check_conditions(model, names: list[str], P: np.ndarray) -> None:
    """The conditions the model's laws put on their parameters (Fs >= Fc, lower <= upper,
    off <= on: :func:`dynsim.core.symbols.require`), for every member's values."""
    by_name = {p.name: p for p in model.parameters}
    syms = [by_name.get(n) for n in names]
    if not relevant_conditions(set(syms)):
        return
    for b in range(P.shape[0]):
        values = {s: sp.Float(float(v)) for s, v in zip(syms, P[b]) if s is not None}
        why = violated(values)
        if why:
            raise ParameterError(why + (_member(b) if P.shape[0] > 1 else ""))


def _check_restitutions(model, names: list[str], P: np.ndarray) -> None:
    """Every contact's restitution, with the parameter values of every member, in [0, 1]."""
    if not any(isinstance(p, Held) for p in model.parameters):
        return
    for h in [p for p in model.parameters if isinstance(p, Held)]:
        d = h.held
        if d is None or d.kind != "contact" or d.restitution.is_number:
            continue
        args = [sp.Symbol(n) for n in names]
        plain = d.restitution.xreplace({s: sp.Symbol(s.name) for s in d.restitution.free_symbols})
        values = np.broadcast_to(sp.lambdify(args, plain, "numpy")(*P.T), (P.shape[0],))
        for b, v in enumerate(values):
            if not (0.0 <= float(v) <= 1.0):
                raise ParameterError(
                    f"the restitution of {d.part} is {d.restitution} = {float(v):.6g}"
                    f"{_member(b) if P.shape[0] > 1 else ''}, outside [0, 1] (0: plastic, 1: "
                    "elastic): give a value within it")


def _member(b: int | None) -> str:
    return "" if b is None else f" (batch member {b})"


def _params_values(model, params, prepared) -> dict:
    """Parameter name -> value (a float, or a 1-D array for a batch), checked; unknown or missing
    names, non-numbers, NaN or infinity and assumption violations are errors."""
    by_name: dict = {}
    for key, value in (params or {}).items():
        name = key_name(key)
        if name in by_name:
            raise ParameterError(f"params gives parameter {name} twice: give it once")
        by_name[name] = value
    known = prepared.parameter_names
    unknown = sorted(set(by_name) - set(known))
    if unknown:
        raise ParameterError(
            f"params gives a value for {unknown[0]!r}, which is not a parameter of this "
            f"model; its parameters are {', '.join(known) or 'none'}"
        )
    missing = [n for n in known if n not in by_name]
    if missing:
        raise ParameterError(
            f"numeric values are needed for parameter(s) {', '.join(missing)}: pass "
            "params={...} with a value for each"
        )
    out = {}
    for rules, name in zip(prepared.rules, known):
        refuse_bool(name, by_name[name])
        out[name] = _numbers(by_name[name], f"parameter {name}", ParameterError,
                             strings=True)
        if rules:
            check_assumptions(rules, name, out[name])
    return out


def _numbers(value, what: str, error=ModelError, strings: bool = False):
    """A finite float, or a 1-D array of finite floats (a batch); errors name ``what``.
    A value with units (``50 * units.cm``) is taken in SI base units (see
    :func:`dynsim.contract.units.si_magnitude`)."""
    if isinstance(value, sp.Expr):
        value = si_magnitude(value)
    if type(value) in (float, int) or isinstance(value, np.floating | np.integer):
        v = float(value)  # the common case, kept cheap: simulate() is called in loops
        if not math.isfinite(v):
            raise error(f"{what} is {v}: give a finite number")
        return v
    if isinstance(value, str | bytes) and not strings:
        raise error(f"{what} must be a number, not the string {value!r}")
    try:
        arr = np.asarray(value)
        if arr.dtype.kind == "c" or isinstance(value, complex):
            raise error(f"{what} must be a real number, not {value!r}")
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise error(f"{what} must be a real number, not {value!r}") from exc
    if arr.ndim > 1:
        raise error(f"{what} must be a number or a 1-D array (a batch), not of shape "
                    f"{arr.shape}")
    if arr.ndim == 1 and arr.size == 0:
        raise error(f"{what} is an empty array: a batch needs at least one member")
    bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
    if bad.size:
        b = int(bad[0]) if arr.ndim else None
        raise error(f"{what} is {arr.reshape(-1)[bad[0]]}{_member(b)}: give a finite number")
    return float(arr) if arr.ndim == 0 else arr


def _x0_values(model, x0) -> list:
    """Initial states in model order; every state needs exactly one finite number."""
    given = _state_keys(model, dict(x0 or {}), "x0")
    missing = [model.state_names[k] for k in range(len(model.states)) if k not in given]
    if missing:
        raise ModelError(
            f"x0 gives no initial value for state(s) {', '.join(missing)}: every state needs "
            "one (keys may be the coordinate, its velocity or the state name)"
        )
    return [_numbers(given[k][1], f"x0 of {model.state_names[k]}")
            for k in range(len(model.states))]


def _batch_size(model, x0_vals, p_vals) -> int | None:
    """The batch size when any value is an array (they must agree), else None."""
    sizes = {}
    for k, v in enumerate(x0_vals):
        if np.ndim(v) == 1:
            sizes[f"x0 of {model.state_names[k]}"] = v.size
    for name, v in p_vals.items():
        if np.ndim(v) == 1:
            sizes[f"parameter {name}"] = v.size
    if not sizes:
        return None
    lengths = {n for n in sizes.values() if n != 1}
    if len(lengths) > 1:
        listed = ", ".join(f"{k}: {n}" for k, n in sizes.items())
        raise ModelError(f"the batch arrays have different lengths ({listed}): give arrays "
                         "of one length (or scalars, shared by every member)")
    return lengths.pop() if lengths else 1


def _callback(model, signals) -> tuple[object, list | None]:
    calls = {j: s.fn for j, s in signals.items() if isinstance(s, _Callable)}
    if not calls:
        return None, None
    errors: list = []
    names = [u.name for u in model.inputs]

    def cb(k, t):
        try:
            v = float(calls[k](t))
        except Exception as exc:  # noqa: BLE001 - reported after the run, never lost
            errors.append((t, f"the input function for {names[k]} raised {exc!r}", exc))
            return float("nan")
        if not math.isfinite(v):
            errors.append((t, f"the input function for {names[k]} returned {v}", None))
        return v

    return build.INPUT_CB(cb), errors


def _rate_of(prepared, p, sp_arr, cb, t: float, x) -> np.ndarray:
    """x' of the compiled model at (t, x) with the run's parameters and inputs (``cb``
    the run's input callback; NaN where the model cannot be evaluated): the field a
    phase portrait draws."""
    x = np.ascontiguousarray(x, dtype=float)
    f = np.zeros(len(x))
    st = prepared.lib.dynsim_rhs(float(t), _ptr(x), _ptr(p), _ptr(sp_arr), _cb_ptr(cb),
                                 _ptr(f), None)
    return f if st == Status.OK else np.full(len(x), np.nan)


def _cb_ptr(cb):
    return ctypes.cast(cb, ctypes.c_void_p) if cb is not None else None


def _ptr(a: np.ndarray) -> int:
    """The address of a C-contiguous array, as the compiled functions take it."""
    return a.ctypes.data


def _breaks(signals, t0, t1, max_steps: int) -> np.ndarray:
    """The signals' breakpoints in (t0, t1), sorted and unique ([inf] when there are none).
    Each ends a step, so more of them than max_steps is refused before the run."""
    if not signals:
        return np.array([np.inf])
    pts = np.unique(np.concatenate([np.asarray(s.breakpoints(t0, t1), dtype=float)
                                    for s in signals.values()] or [np.zeros(0)]))
    if pts.size > MAX_EDGES:
        raise ModelError(f"the input signals have {pts.size:,} edges in [{t0:g}, {t1:g}], "
                         f"more than {MAX_EDGES:,}: every edge ends an integration step")
    if pts.size >= max_steps:
        raise ModelError(f"the input signals have {pts.size:,} edges in [{t0:g}, {t1:g}], and "
                         f"every edge ends a step: raise max_steps (now {max_steps:,}) above "
                         "that")
    return np.ascontiguousarray(pts if pts.size else [np.inf], dtype=float)


# ------------------------------------------------------------------------- interruption --
class _SigintWatch:
    """Ctrl-C (SIGINT from a terminal, another process or this one) during C runs.

    While C runs, no thread can run Python's SIGINT handler for it; but that handler's C
    part writes the signal's number to the wakeup fd (signal.set_wakeup_fd) at once, in
    whichever thread the signal lands. A watcher thread blocked on that pipe sets the stop
    flag of every run in progress (each C loop polls its flag every step); a run on the
    main thread then gets the KeyboardInterrupt as usual once its call returns. The byte
    is passed on to any wakeup fd that was set before (an asyncio loop's).

    The wakeup fd can only be set from the main thread: a main-thread run sets it for the
    call's duration, and :meth:`install` sets it for good where nothing else holds it, so
    that runs in other threads (a thread pool, a GUI's worker) are stopped too. A process
    that ignores SIGINT (SIG_IGN: started with nohup, or in the background of a shell
    without job control) never sees the signal, here as in pure Python.
    """

    def __init__(self):
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)
        self.stops: dict[int, np.ndarray] = {}
        self.lock = threading.Lock()
        self.forward = -1
        threading.Thread(target=self._watch, name="dynsim-sigint", daemon=True).start()

    def _watch(self):
        while True:
            data = os.read(self.read_fd, 64)
            if not data:
                return
            if signal.SIGINT in data:
                with self.lock:
                    for stop in self.stops.values():
                        stop[0] = 1
            if self.forward not in (-1, self.write_fd):
                try:
                    os.write(self.forward, data)
                except OSError:
                    pass

    def install(self) -> None:
        """Hold the wakeup fd from now on if no one else does (main thread only)."""
        try:
            old = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
        except (ValueError, OSError):
            return
        if old not in (-1, self.write_fd):  # someone else's: leave it to them
            signal.set_wakeup_fd(old)

    def run(self, call, stop: np.ndarray) -> None:
        """``call`` with ``stop`` set by a SIGINT; on the main thread the wakeup fd is ours
        for the call's duration."""
        with self.lock:
            self.stops[id(stop)] = stop
        try:
            if threading.current_thread() is not threading.main_thread():
                call()
                return
            try:
                forward = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
            except (ValueError, OSError):  # no pipes as wakeup fd here
                call()
                return
            if forward != self.write_fd:
                self.forward = forward
            try:
                call()
            finally:
                signal.set_wakeup_fd(forward)
        finally:
            with self.lock:
                self.stops.pop(id(stop), None)


_watch: _SigintWatch | None = None
_watch_lock = threading.Lock()


def _watcher() -> _SigintWatch:
    global _watch
    with _watch_lock:
        if _watch is None:
            _watch = _SigintWatch()
            if threading.current_thread() is threading.main_thread():
                _watch.install()
    return _watch


def _forget_watcher_after_fork() -> None:
    # the child has no watcher thread: a pipe nobody reads would swallow its Ctrl-C
    global _watch
    if _watch is not None:
        try:
            old = signal.set_wakeup_fd(-1)
            if old != _watch.write_fd:  # pragma: no cover - someone else's: put it back
                signal.set_wakeup_fd(old)
        except (ValueError, OSError):  # pragma: no cover - forked from another thread
            pass
    _watch = None


os.register_at_fork(after_in_child=_forget_watcher_after_fork)
if threading.current_thread() is threading.main_thread() and \
        signal.getsignal(signal.SIGINT) not in (signal.SIG_IGN, signal.SIG_DFL, None):
    _watcher()  # runs started later from other threads are stopped by Ctrl-C too


def _interruptibly(calls, stop: np.ndarray, pool: ThreadPoolExecutor | None = None) -> bool:
    """Run the C calls (each polls stop[0] every step) so that Ctrl-C stops them; returns
    whether it did. A single call runs under :class:`_SigintWatch` in this thread; the
    calls of a batch run in its pool while this thread waits, under the watch too (on the
    main thread a KeyboardInterrupt also sets the flag and waits for the loops to
    return).
    """
    watch = _watcher()
    if pool is None:
        try:
            for call in calls:
                watch.run(call, stop)
            # the KeyboardInterrupt of a Ctrl-C is raised as soon as the call returns
        except KeyboardInterrupt:
            stop[0] = 1
        return bool(stop[0])

    def wait():
        futures = [pool.submit(call) for call in calls]
        for fut in futures:
            while True:
                try:
                    fut.result(timeout=0.05)
                    break
                except FutureTimeout:
                    continue
                except KeyboardInterrupt:
                    stop[0] = 1

    watch.run(wait, stop)
    return bool(stop[0])


# -------------------------------------------------------------------------------- run ----
def simulate(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
             params: Mapping | None = None, rtol: float = 1e-6, atol=1e-9,
             method: str = "auto", t_eval=None, events: Sequence[Event] | None = None,
             max_steps: int = 1_000_000, first_step: float | None = None,
             max_step: float | None = None, progress: bool | Callable | None = None,
             step: float | None = None) -> Trajectory:
    """Integrate ``model`` from t0 to t_end (``t_span`` = t_end or (t0, t_end), finite).

    x0: a value for every state (keys: coordinate, velocity or state name); inputs: a
    signal per input (number, ds.signals signal or function of t); params: a number for
    every parameter (consistent with its declared assumptions). rtol: relative tolerance;
    atol: absolute tolerance, one number, a dict by state or one per state (states in mixed
    units). first_step, max_step: positive or None. method: see
    :mod:`dynsim.numeric.integrators` (``"auto"``, the default, switches between RK45 and
    Radau inside the loop; ``res.stats["methods"]`` lists (t, method) from which each
    ran); ``"expm"`` gives the exact response of a linear
    time-invariant model to constant, step and pulse inputs (no compilation, step size or
    tolerance; see :mod:`dynsim.numeric.lti` and ``_simulate_exact``). Without ``t_eval``
    every accepted step is returned (with both sides of each event); with it, the dense
    output at those times (increasing, inside the span). A failure raises SimulationError
    carrying the trajectory computed before it; Ctrl-C raises SimulationInterrupted,
    likewise. Arrays among the x0 or params values run a batch instead (see
    :func:`simulate_batch`), with the same options. progress: None draws a bar of the
    simulated time (tqdm) once the run has taken 2 s, True at once, False never; a function
    f(done, total) is told the simulated time done (from t0) instead, from dynsim's progress
    thread every 0.1 s and at the end (as in simulate_batch and sweep, whose unit is members).

    Non-smooth functions (sign, Abs, Heaviside, Max/Min, Piecewise conditions, in the
    equations and the mass matrix alike) switch only at their surfaces g = 0, located as
    events (``res.switches``). A run that starts, or comes to rest, on a surface takes the
    law Filippov's and Modelica's rule gives: the one side whose law carries the state off
    the surface into that side; if both do, the model's own value on the surface (sign(0) =
    0, Heaviside(0, h0) = h0, ``x >= 0`` holds at 0 and ``x > 0`` does not) and the side its
    flow leaves to, or the surface itself if that value keeps the state on it (held until
    the state leaves, which is then a switch). If both laws push the state onto the
    surface (sticking, a sliding mode) the run stops with a SimulationError naming it.
    """
    model = contract_of(model)
    _dicts(model, x0, inputs, params)
    events = _events(model, events)
    # the same run again, with other output times (its dense output: Trajectory.dense)
    rerun = functools.partial(
        simulate, model, t_span, x0=x0, inputs=inputs, params=params, rtol=rtol, atol=atol,
        method=method, events=events, max_steps=max_steps, first_step=first_step,
        max_step=max_step, progress=False, step=step)
    if isinstance(method, str) and method.lower() in EXACT:
        return _rerunnable(_simulate_exact(model, t_span, x0, inputs, params, t_eval, events,
                                           max_steps), rerun, t_eval)
    if isinstance(method, str) and method.lower() in integrators.SYMPLECTIC:
        return _rerunnable(_simulate_fixed(model, t_span, x0, inputs, params, t_eval, events,
                                           max_steps, method.lower(), step, atol, progress),
                           rerun, t_eval)
    if step is not None:
        raise ModelError("step= is the fixed step of the symplectic methods (method="
                         "'symplectic', 'gauss4', 'gauss6', 'verlet'); an adaptive method "
                         "takes first_step= and max_step=")
    opts = _options(model, t_span, rtol, atol, method, t_eval, max_steps, first_step,
                    max_step)
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    x_vals = _x0_values(model, x0)
    if any(np.ndim(v) for v in x_vals) or any(np.ndim(v) > 0
                                               for v in dict(params or {}).values()):
        return simulate_batch(model, t_span, x0=x0, inputs=inputs, params=params,
                              t_eval=t_eval, rtol=rtol, atol=atol, method=method,
                              max_steps=max_steps, first_step=first_step, max_step=max_step,
                              events=events, progress=progress)
    t_start = time.perf_counter()
    prep = _prepared(model, events, signals, jacobian=opts.method.uses_jacobian)
    p_vals = _params_values(model, params, prep)
    p = np.array([float(p_vals[n]) for n in prep.parameter_names] or [0.0])
    x = np.array([float(v) for v in x_vals])
    check_initial(model, prep.code.parameters, x, p, opts.t0, opts.rtol)
    _check_restitutions(model, prep.parameter_names, np.atleast_2d(p))
    _check_conditions(model, prep.parameter_names, np.atleast_2d(p))
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    breaks = _breaks(signals, opts.t0, opts.t1, opts.max_steps)
    result = _run_one(prep, model, events, signals, opts, p, x, sp_arr, breaks,
                      progress=progress)
    result.stats["wall_time"] = time.perf_counter() - t_start
    result._rate = functools.partial(_rate_of, prep, p, sp_arr, _callback(model, signals)[0])
    if t_eval is None:  # for plots: the inputs' edges, drawn sharp (Trajectory.refined)
        result._edges = breaks[np.isfinite(breaks)]
    return _rerunnable(result, rerun, t_eval)


def _rerunnable(result: Trajectory, rerun, t_eval) -> Trajectory:
    """``result`` with the means to run it again at other output times (``_rerun``), which
    its dense output, refined plots and exact figures take; ``_grid``: it had t_eval."""
    result._rerun = rerun
    result._grid = t_eval is not None
    result._t_end = _span(rerun.args[1])[1]
    return result


# the exact response of a linear time-invariant model (see :mod:`dynsim.numeric.lti`)
EXACT = (integrators.EXACT[0], "exact")
# the output times of an exact response without t_eval: this many, evenly spaced
EXACT_POINTS = 1001


def _simulate_exact(model, t_span, x0, inputs, params, t_eval, events,
                    max_steps) -> Trajectory:
    """``method="expm"``: the exact response of an LTI model to piecewise-constant inputs,
    with no code generation, compilation, step size or tolerance (see
    :mod:`dynsim.numeric.lti`). Without t_eval the states are given at EXACT_POINTS evenly
    spaced times and at every input edge."""
    t_start = time.perf_counter()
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
    result = Trajectory(t, xs, model.state_names, model.states, ys, model.output_names, us,
                        [u.name for u in model.inputs], [], [], stats,
                        status=Status.NONFINITE.summary if failure else "ok", message=failure)
    if failure:
        raise SimulationError(f"simulation failed: {failure}", result)
    stats["wall_time"] = time.perf_counter() - t_start
    return result


def _simulate_fixed(model, t_span, x0, inputs, params, t_eval, events, max_steps, name,
                    step, atol, progress) -> Trajectory:
    """A fixed-step symplectic run (csrc/solvers.c, dynsim_fixed): Gauss-Legendre of order
    4 or 6, or Stormer-Verlet for a separable model. Symplecticity (energy error bounded
    over long runs, no drift) holds for Hamiltonian systems in canonical coordinates (q, p),
    as ds.Hamiltonian(...).state_space() gives, or (q, q') with a constant mass matrix.
    No events, switching surfaces or input edges: the steps are uniform."""
    scheme, order, _ = integrators.SYMPLECTIC[name]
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
    opts = _options(model, t_span, 1e-6, atol, "RK45", t_eval, max_steps, None, None)
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    prep = _prepared(model, [], signals, jacobian=False)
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
    x_vals = _x0_values(model, x0)
    if any(np.ndim(v) for v in x_vals):
        raise ModelError(f"method={name!r} runs one member at a time")
    p_vals = _params_values(model, params, prep)
    p = np.array([float(p_vals[n]) for n in prep.parameter_names] or [0.0])
    x = np.array([float(v) for v in x_vals])
    check_initial(model, prep.code.parameters, x, p, opts.t0, opts.rtol)
    _check_conditions(model, prep.parameter_names, np.atleast_2d(p))
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    cb, cb_errors = _callback(model, signals)
    te = opts.t_eval
    run, keep = _run_struct(prep, model, [], opts, p, sp_arr, cb, integrators.RK45.id, te,
                            breaks, record=te is None, signals=signals)
    xw = x.copy()
    run.t_now = opts.t0
    t_int = time.perf_counter()
    with track("simulate", opts.t1 - opts.t0, lambda: run.t_now - opts.t0, unit="s",
               show=progress):
        interrupted = _interruptibly(
            [lambda: prep.lib.dynsim_fixed(ctypes.byref(run), opts.t0, opts.t1, _ptr(xw),
                                           n_steps, scheme)], keep["stop"])
    t_done = time.perf_counter()
    run.method_used = integrators.RK45.id  # (for _collect; the stats name the method)
    try:
        result = _collect(run, keep, prep, model, [], te, x, opts.t0, cb)
        status = Status(run.status)
    finally:
        prep.lib.dynsim_free(ctypes.byref(run))
    result.stats.update({"method": name if name != "symplectic" else "gauss6",
                         "fixed_step": (opts.t1 - opts.t0) / n_steps, "order": order,
                         "fixed_point_sweeps": int(run.njev), "compile_time": prep.compile_time,
                         "integration_time": t_done - t_int})
    message = ""
    if status.failed and status is not Status.INTERRUPTED:
        at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names,
                                                          keep["x_fail"][:nx]))
        hint = (" (the stage equations' fixed-point iteration did not settle: take a "
                "smaller step)" if status is Status.NOT_CONVERGED else "")
        result.status = status.summary
        message = (f"the {name} run failed at t = {run.t_fail:.10g} ({at}): "
                   f"{status.summary}{hint}")
    return _finished(result, status, interrupted, cb_errors, message,
                     "interrupted (Ctrl-C): the result holds the run so far")


def _finished(result, status, interrupted: bool, cb_errors, message: str,
              interrupted_message: str):
    """The end of one compiled run: Ctrl-C raises SimulationInterrupted, a failed input
    function or a failed run SimulationError (each with the result so far); else the
    result."""
    if interrupted or status is Status.INTERRUPTED:
        result.message = message or interrupted_message
        raise SimulationInterrupted(result.message, result)
    if cb_errors:
        t_err, text, exc = cb_errors[0]
        result.status, result.message = "input function failed", f"{text} at t = {t_err:g}"
        raise SimulationError(result.message, result) from exc
    if status.failed:
        result.message = message
        raise SimulationError(message, result)
    return result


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


def _run_one(prep, model, events, signals, opts: Options, p, x, sp_arr, breaks,
             m_id: int | None = None, progress: bool | None = False) -> Trajectory:
    """One compiled run; raises SimulationError (with the partial result) on failure.
    progress: see :func:`simulate` (the bar reads the loop's ``t_now``)."""
    cb, cb_errors = _callback(model, signals)
    if m_id is None:
        m_id = opts.method.id  # auto decides in the compiled loop (solvers.c auto_decide)
    te = opts.t_eval
    run, keep = _run_struct(prep, model, events, opts, p, sp_arr, cb, m_id, te, breaks,
                            record=te is None, signals=signals)
    t_int = time.perf_counter()
    xw = x.copy()
    run.t_now = opts.t0
    with track("simulate", opts.t1 - opts.t0, lambda: run.t_now - opts.t0, unit="s",
               show=progress):
        interrupted = _interruptibly(
            [lambda: prep.lib.dynsim_simulate(ctypes.byref(run), opts.t0, opts.t1,
                                              _ptr(xw))], keep["stop"])
    t_done = time.perf_counter()
    try:
        result = _collect(run, keep, prep, model, events, te, x, opts.t0, cb)
        status = Status(run.status)
        rate = (_rate_at_failure(prep, keep, cb, run, len(model.states))
                if status is Status.SMALL_STEP else float("nan"))
        message = (_failure_message(run, model, rate, opts.t1 - opts.t0, prep.mass_block,
                                    _surface_names(prep, model), prep.code.labels,
                                    prep.code.kinds, len(events))
                   if status.failed else "")
        if status.failed and _no_law_at_failure(prep, keep, cb, run, model):
            message = _no_mode_message(run, model)
        if status.failed:  # a multiplier model: name the constraint the state had left
            message += drift_note(model, prep.code.parameters, keep["x_fail"][:len(x)], p,
                                  run.t_fail)
    finally:
        prep.lib.dynsim_free(ctypes.byref(run))
    result.stats.update({
        "compile_time": prep.compile_time, "compile_cached": prep.cached,
        "integration_time": t_done - t_int, "wall_time": t_done - t_int,
    })
    return _finished(result, status, interrupted, cb_errors, message,
                     "interrupted (Ctrl-C) as the run ended: it is complete")


#: steps per period of a periodic input that a switching surface or an event watches
WATCH_STEPS = 16


def _watching_step(code, signals: dict, opts: Options) -> float:
    """The largest step (0: unbounded) for a run whose switching surfaces or events depend
    on inputs: at most the given max_step and 1/WATCH_STEPS of each watched periodic
    input's period. Crossings are looked for at five points of each step (csrc/solvers.c,
    locate): a state that barely moves (a rectifier's capacitor, decaying while its
    diode blocks) lets the step outgrow the period of the sine that brings the diode on
    again, and a crossing and its return within one step are not seen."""
    h = opts.max_step or 0.0
    for j in code.watched_inputs:
        sig = signals.get(j)
        period = None if sig is None else sig.period_after(opts.t0)
        if period and math.isfinite(period):
            h = min(h, period / WATCH_STEPS) if h else period / WATCH_STEPS
    return h


def _run_struct(prep, model, events, opts: Options, p, sp_arr, cb, m_id, te, breaks, record,
                signals: dict | None = None):
    nx = len(model.states)
    ev_dir = np.array([ev.direction for ev in events] or [0], dtype=np.int32)
    ev_term = np.array([int(ev.terminal) for ev in events] or [0], dtype=np.int32)
    x_fail = np.zeros(max(nx, 1))
    n_eval = 0 if te is None else te.size
    x_eval = np.zeros((max(n_eval, 1), max(nx, 1)))
    ng = prep.code.ng
    m_eval = np.zeros((max(n_eval, 1), max(_NW * ng, 1)))
    te_arr = te if te is not None and te.size else np.zeros(1)
    stop = np.zeros(1, dtype=np.intc)
    run = build.Run()
    run.method = m_id
    run.rtol, run.atol = opts.rtol, opts.atol.ctypes.data
    run.h0 = opts.first_step or 0.0
    run.hmax = _watching_step(prep.code, signals or {}, opts)
    run.max_steps = opts.max_steps
    run.t_eval, run.n_eval, run.x_eval = te_arr.ctypes.data, n_eval, x_eval.ctypes.data
    run.breaks = breaks.ctypes.data
    run.n_breaks = int(np.sum(np.isfinite(breaks)))
    run.p, run.sp = p.ctypes.data, sp_arr.ctypes.data
    run.cb = _cb_ptr(cb)
    run.ev_dir, run.ev_terminal = ev_dir.ctypes.data, ev_term.ctypes.data
    run.record_steps = int(record)
    run.x_fail = x_fail.ctypes.data
    run.stop = stop.ctypes.data
    run.m_eval = m_eval.ctypes.data if ng and n_eval else None
    keep = dict(breaks=breaks, ev_dir=ev_dir, ev_term=ev_term, x_fail=x_fail, x_eval=x_eval,
                m_eval=m_eval,
                te=te_arr, p=p, sp=sp_arr, cb=cb, atol=opts.atol, stop=stop)
    return run, keep


_NW = codegen.MODE_WORD  # numbers per surface in the modes recorded at each point
_KIND = codegen.SurfaceKind


def _collect(run, keep, prep, model, events, te, x0, t0, cb) -> Trajectory:
    nx, ng = len(model.states), prep.code.ng
    ms = None  # the modes held at each point (NG each), which the outputs depend on
    if te is None:
        n = run.n_rec
        t = np.ctypeslib.as_array(run.ts, shape=(n,)).copy() if n else np.array([t0])
        xs = (np.ctypeslib.as_array(run.xs, shape=(n * nx,)).reshape(n, nx).copy()
              if n and nx else np.zeros((len(t), nx)) if not nx else np.tile(x0, (1, 1)))
        if ng and n:
            ms = np.ctypeslib.as_array(run.ms, shape=(n * _NW * ng,)).reshape(n, _NW * ng).copy()
        if Status(run.status).failed and n and run.t_fail > t[-1]:
            t = np.append(t, run.t_fail)
            xs = np.vstack([xs, keep["x_fail"][:nx]])
            if ms is not None:
                ms = np.vstack([ms, ms[-1:]])
    else:
        n = run.n_eval_done
        t = te[:n].copy()
        xs = keep["x_eval"][:n, :nx].copy()
        if ng:
            ms = keep["m_eval"][:n, :_NW * ng].copy()
    ny, nu = prep.code.ny, prep.code.nu
    us = np.zeros((len(t), max(nu, 1)))
    ys = np.zeros((len(t), max(ny, 1)))
    if len(t):
        xs_c = np.ascontiguousarray(xs if nx else np.zeros((len(t), 1)))
        ms_c = None if ms is None or len(ms) != len(t) else np.ascontiguousarray(ms)
        prep.lib.dynsim_signals(len(t), _ptr(np.ascontiguousarray(t)), _ptr(xs_c),
                                None if ms_c is None else _ptr(ms_c),
                                _ptr(keep["p"]), _ptr(keep["sp"]), _cb_ptr(cb), _ptr(us),
                                _ptr(ys))
    names = model.state_names
    surfaces = _surface_names(prep, model) if run.n_ev else []
    ev_list, switches = [], []
    if run.n_ev and nx:
        XB = np.ctypeslib.as_array(run.ev_xb, shape=(run.n_ev, nx)).tolist()
        XA = np.ctypeslib.as_array(run.ev_xa, shape=(run.n_ev, nx)).tolist()
    else:
        XB = XA = [[]] * run.n_ev
    TE = np.ctypeslib.as_array(run.ev_t, shape=(run.n_ev,)).tolist() if run.n_ev else []
    IDX = np.ctypeslib.as_array(run.ev_k, shape=(run.n_ev,)).tolist() if run.n_ev else []
    for k in range(run.n_ev):
        idx = IDX[k]
        before = dict(zip(names, XB[k]))
        after = dict(zip(names, XA[k]))
        ng, nev = prep.code.ng, len(events)
        kinds, labels = prep.code.kinds, prep.code.labels
        if idx < ng and kinds[idx] == _KIND.GAP:  # a closing impact on a contact
            ev_list.append(EventRecord(TE[k], f"impact {labels[idx]}", before, after))
        elif idx < ng and kinds[idx] == _KIND.PLAY:  # a play operator engages or releases
            switches.append(EventRecord(TE[k], f"backlash of {labels[idx]}", before,
                                        after))
        elif idx < ng and kinds[idx] == _KIND.HYST:  # a relay switches
            switches.append(EventRecord(TE[k], f"relay {labels[idx]}", before, after))
        elif idx < ng and kinds[idx] == _KIND.DIODE:  # an ideal diode turns on or off
            switches.append(EventRecord(TE[k], f"diode {labels[idx]}", before, after))
        elif idx < ng and kinds[idx] == _KIND.FLOOR:  # a held integer steps
            switches.append(EventRecord(TE[k], labels[idx], before, after))
        elif idx < ng:
            switches.append(EventRecord(TE[k], surfaces[idx], before, after))
        elif idx < ng + nev:
            ev_list.append(EventRecord(TE[k], events[idx - ng], before, after))
        elif idx < 2 * ng + nev:  # the state starts sliding on (sticking to) a surface
            j = idx - ng - nev
            name = (f"rest on {labels[j]}" if kinds[j] == _KIND.CONTACT
                    else f"slide on {surfaces[j]} = 0")
            ev_list.append(EventRecord(TE[k], name, before, after))
        else:  # ... and leaves it (a friction contact breaking away, a contact lifting off)
            j = idx - 2 * ng - nev
            name = (f"lift off {labels[j]}" if kinds[j] == _KIND.CONTACT
                    else f"leave {surfaces[j]} = 0")
            ev_list.append(EventRecord(TE[k], name, before, after))
    stats = {"steps": run.nsteps, "rejected_steps": run.nrej, "rhs_evaluations": run.nfev,
             "samples": run.n_samples,
             "jacobian_evaluations": run.njev, "lu_decompositions": run.nlu,
             "method": integrators.by_id(run.method_used).name}
    if np.isfinite(run.t_switch):
        stats["switched_to_radau_at"] = run.t_switch
    if run.n_sw:  # auto: which method ran from when
        stats["methods"] = [(float(run.sw_t[k]), integrators.by_id(run.sw_m[k]).name)
                            for k in range(run.n_sw)]
    _warn_nonfinite_outputs(t, xs, ys[:, :ny], model.output_names)
    out = Trajectory(t, xs, names, model.states, ys[:, :ny], model.output_names, us[:, :nu],
                     [u.name for u in model.inputs], ev_list, switches, stats,
                     status=Status(run.status).summary)
    out._point_rates = functools.partial(_rates_at, prep, t, xs, ms, keep, cb, names,
                                         model.output_names)
    return out


def _rates_at(prep, t, xs, ms, keep, cb, state_names, output_names) -> dict:
    """The rates along the flow at the run's points, {name: array}: each state's x' and
    each output's y' from the compiled model (``dynsim_rates``) with the modes held there,
    NaN where a point's rate is not the flow's own (a sliding point)."""
    nx, ny = len(state_names), len(output_names)
    n = len(t)
    fs, yrs = np.zeros((max(n, 1), max(nx, 1))), np.zeros((max(n, 1), max(ny, 1)))
    if n:
        xs_c = np.ascontiguousarray(xs if nx else np.zeros((n, 1)))
        ms_c = None if ms is None or len(ms) != n else np.ascontiguousarray(ms)
        prep.lib.dynsim_rates(n, _ptr(np.ascontiguousarray(t, dtype=float)), _ptr(xs_c),
                              None if ms_c is None else _ptr(ms_c), _ptr(keep["p"]),
                              _ptr(keep["sp"]), _cb_ptr(cb), _ptr(fs), _ptr(yrs))
    rates = {name: fs[:n, k].copy() for k, name in enumerate(state_names)}
    rates.update({name: yrs[:n, k].copy() for k, name in enumerate(output_names)})
    return rates


def _rate_at_failure(prep, keep, cb, run, nx) -> float:
    """max |x'| where the run stopped (inf or NaN when it cannot be evaluated)."""
    x = np.ascontiguousarray(keep["x_fail"][:max(nx, 1)])
    f = np.zeros(max(nx, 1))
    st = prep.lib.dynsim_rhs(run.t_fail, _ptr(x), _ptr(keep["p"]), _ptr(keep["sp"]),
                             _cb_ptr(cb), _ptr(f), None)
    return float(np.max(np.abs(f[:nx]))) if st == Status.OK and nx else float("nan")


def _no_law_at_failure(prep, keep, cb, run, model) -> bool:
    """True when the model has no law where the run stopped: a Piecewise that is nan
    outside its conditions on purpose (a switched circuit's modes, joined.join_modes)."""
    if not any(sp.sympify(e).has(sp.nan) for e in model.phi):
        return False
    return not math.isfinite(_rate_at_failure(prep, keep, cb, run, len(model.states)))


def _no_mode_message(run, model) -> str:
    xf = np.ctypeslib.as_array(ctypes.cast(run.x_fail, ctypes.POINTER(ctypes.c_double)),
                               shape=(max(len(model.states), 1),))[:len(model.states)]
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names, xf))
    return (f"at t = {run.t_fail:.10g} ({at}) no mode of the circuit's ideal switches and "
            "diodes is consistent: no combination satisfies every element's law there (a "
            "diode would have to conduct into a capacitor it shorts, the state breaks a "
            "constraint of the mode it is in, such as an inductor current an open switch "
            "fixes at 0, or the mode it needs has no netlist: every diode of a bridge "
            "blocking leaves its load floating, whose potentials the ideal elements leave "
            "undetermined); check the initial state, or give the elements a finite Roff "
            "(or Ron > 0); the result holds the run up to there")


def _surface_names(prep, model) -> list[str]:
    """The switching surfaces in the user's names (the generated code calls them x[i],
    u[j] and p[k])."""
    names = {"x": model.state_names, "u": [u.name for u in model.inputs],
             "p": prep.parameter_names}
    return [re.sub(r"\b([xup])\[(\d+)\]", lambda m: names[m.group(1)][int(m.group(2))], s)
            for s in prep.code.surfaces]


def _zeno_hint(run, surfaces, labels, kinds, n_events: int) -> str:
    """What to do about accumulating events, by what the last one was: a user event (a
    bounce written as an event with a reset), a contact's impacts, a relay's switchings
    or a non-smooth function's surface (a finite-time convergent switching law)."""
    ng = len(surfaces)
    last = run.ev_k[run.n_ev - 1] if run.n_ev else -1
    if ng <= last < ng + n_events:
        return ("a bouncing ball that comes to rest is a contact: ds.Stop(node, lower=..., "
                "restitution=e) ends its bounces in resting contact; otherwise make the "
                "event terminal, or stop the run before t")
    # a surface's own crossing, or the state starting or ending to slide on it
    j = last if 0 <= last < ng else (last - ng - n_events) % ng if ng and last >= 0 else -1
    kind = kinds[j] if 0 <= j < len(kinds) else None
    label = labels[j] if 0 <= j < len(labels) and labels[j] else None
    if kind in (_KIND.CONTACT, _KIND.GAP):
        return (f"the impacts on {label or 'a contact'} accumulate faster than they can be "
                "resolved; the result holds the motion up to there (a restitution closer "
                "to 0 brings the contact to rest sooner)")
    if kind == _KIND.HYST:
        return (f"the relay {label or ''} switches ever faster (chatter): widen its "
                "hysteresis band, or check the sign of its feedback").replace("  ", " ")
    if kind == _KIND.PLAIN and 0 <= j < ng:
        return (f"the switching surface {surfaces[j]} = 0 is crossed ever faster: a "
                "switching law that converges in finite time (x'' = -a sign(x) - b "
                "sign(x'), a twisting controller, settles at t after infinitely many "
                "switchings) or chatter; the run up to t is valid, and the state there is "
                "where the switchings converge. To go on past t, replace the sign by a "
                "smooth saturation (tanh(s/eps)) or start a new run there")
    return "the result holds the run up to there; stop the run before t"


def _failure_message(run, model, rate: float = float("nan"), span: float = 1.0,
                     mass_block: int = 0, surfaces=(), labels=(), kinds=(),
                     n_events: int = 0) -> str:
    """Why the run stopped, where, and what to do; one branch per failing Status. ``rate``
    is max |x'| at the failure point (a blow-up shows there before the state is large);
    ``kinds`` (of the surfaces) and ``n_events`` (the user's events) say what the events
    were."""
    xf = np.ctypeslib.as_array(ctypes.cast(run.x_fail, ctypes.POINTER(ctypes.c_double)),
                               shape=(max(len(model.states), 1),))[:len(model.states)]
    at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(model.state_names, xf))
    t = run.t_fail
    status = Status(run.status)
    size = 1.0 + (float(np.max(np.abs(xf))) if xf.size else 0.0)
    if status is Status.NONFINITE and run.saw_nonfinite & 2 and not run.saw_nonfinite & 1:
        return (f"the Jacobian of the model is NaN or Inf at t = {t:.10g} ({at}), although the "
                "right-hand side is finite there (a cube or square root at zero?): Radau "
                "needs it; try method='RK45'")
    if status is Status.SMALL_STEP:
        if run.saw_nonfinite & 1:
            hint = ("the right-hand side gave NaN or Inf on the way (a square root or "
                    "logarithm of a negative number, a division by zero?)")
        elif size > 1e10 or rate * min(span, 1.0) > 1e10 * size:
            hint = (f"the state or its rate grows without bound there (max |x'| = {rate:.3g}): "
                    "a finite-time blow-up, " + ("a (nearly) singular mass matrix, "
                                                 if mass_block else "")
                    + "or parameters of wildly different scales?")
        else:
            hint = ("the model may be stiff (try method='Radau'), have a discontinuity that "
                    "no event marks, or a singular mass matrix there")
        return f"the step size fell below the smallest resolvable at t = {t:.10g} ({at}): {hint}"
    if status is Status.NONFINITE:
        return (f"the model returned NaN or Inf at t = {t:.10g} ({at}): check the initial "
                "state and parameters (a division by zero? a square root or fractional power "
                "of a negative number? z**(1/3) is the principal root, complex for z < 0: "
                "write sympy.real_root(z, 3) for the real one)")
    if status is Status.MAX_STEPS:
        return (f"more than max_steps = {run.max_steps} steps were needed by t = {t:.10g} "
                f"({at}): raise max_steps (or max_step, if it is small)")
    if status is Status.ZENO:
        return (f"events accumulate at t = {t:.10g} at ever smaller intervals (Zeno behaviour "
                f"or chatter, {run.n_ev} events): stopped there ({at}); "
                + _zeno_hint(run, surfaces, labels, kinds, n_events))
    if status is Status.SINGULAR:
        return (f"the mass matrix became singular at t = {t:.10g} ({at}): a coordinate lost "
                "its inertia there (a singular configuration)")
    if status is Status.NOMEM:
        return (f"memory ran out at t = {t:.10g} ({at}) while recording the trajectory: "
                "stopped with what was recorded; pass t_eval to keep fewer points")
    last = run.ev_k[run.n_ev - 1] if run.n_ev else -1
    if status is Status.SLIDING:
        where = (f"the switching surface {surfaces[last]} = 0" if 0 <= last < len(surfaces)
                 else "a switching surface")
        if 0 <= last < len(labels) and labels[last]:  # a held integer, a play operator
            where = f"an edge of {labels[last]}"
        return (f"the motion on {where} at t = {t:.10g} ({at}) "
                "cannot be decided: the laws on its two sides push the state onto it, but no "
                "combination of them keeps it there (the surface's rate does not depend on "
                "the mode, or several surfaces meet and their sliding motions have no "
                "solution); the result holds the run up to there")
    if status is Status.OUTSIDE and 0 <= last < len(kinds) and kinds[last] == _KIND.DIODE:
        return (f"the state at t = {t:.10g} ({at}) has the ideal diode {labels[last]} "
                "blocking with its voltage above Vf: the capacitor it feeds would "
                "charge in no time, an impulse of current the ideal diode cannot carry; "
                "start (or reset) the capacitor at the source's voltage less Vf, or above it")
    if status is Status.OUTSIDE:
        part = labels[last] if 0 <= last < len(labels) and labels[last] else "a contact"
        gap = surfaces[last] if 0 <= last < len(surfaces) else "its gap"
        return (f"the state at t = {t:.10g} ({at}) is beyond the stop of {part}: its gap "
                f"{gap} is negative, or zero and closing; start with the gap open (> 0) or "
                "closed at rest (= 0), and keep resets outside the stops")
    if status is Status.RESTITUTION:
        part = labels[last] if 0 <= last < len(labels) and labels[last] else "a contact"
        return (f"an impact at t = {t:.10g} ({at}) on {part} has a restitution outside "
                "[0, 1] (check its parameter value: 0 is plastic, 1 elastic)")
    if status is Status.INTERRUPTED:
        return f"interrupted (Ctrl-C) at t = {t:.10g} ({at}): the result holds the run so far"
    return f"the simulation failed at t = {t:.10g} ({at}): {status.summary}"


def simulate_batch(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
                   params: Mapping | None = None, t_eval=None, rtol: float = 1e-6,
                   atol=1e-9, method: str = "auto", max_steps: int = 1_000_000,
                   first_step: float | None = None, max_step: float | None = None,
                   workers: int | None = None, events: Sequence[Event] | None = None,
                   progress: bool | Callable | None = None) -> BatchTrajectory:
    """One simulation per member: x0 and params entries may be 1-D arrays (of one length)
    or scalars (shared). Each member keeps its own step size; all share t_eval (201 points
    by default) and every option of :func:`simulate`. Members run in parallel threads (the
    C loop releases the GIL).

    A member that fails leaves NaN in its rows after the failure, and the batch raises
    SimulationError naming each failed member (index and reason); its ``result`` is the
    BatchTrajectory, with ``status``, ``messages`` and ``failed`` per member. Events act in
    every member (resets, terminal stops); a member stopped by a terminal event has status
    "terminal event" and NaN at the times after its stop. The members' event lists are
    not kept (simulate a member alone for its list). progress: a bar of the members done
    (tqdm), as in :func:`simulate`.
    """
    model = contract_of(model)
    _dicts(model, x0, inputs, params)
    events = _events(model, events)
    t_start = time.perf_counter()
    if isinstance(method, str) and method.lower() in EXACT:
        raise ModelError("method='expm' runs one model at a time: give numbers in x0 and "
                         "params, or use method='auto' for a batch")
    opts = _options(model, t_span, rtol, atol, method, t_eval, max_steps, first_step,
                    max_step)
    if opts.t_eval is None:
        opts = replace(opts, t_eval=np.linspace(opts.t0, opts.t1, 201))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ModelError(f"workers must be a positive whole number or None, not {workers!r}")
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    prep = _prepared(model, events, signals, jacobian=opts.method.uses_jacobian)
    x_vals = _x0_values(model, x0)
    p_vals = _params_values(model, params, prep)
    batch = _batch_size(model, x_vals, p_vals) or 1
    nx = len(model.states)
    X = np.ascontiguousarray(np.stack([np.broadcast_to(v, (batch,)) for v in x_vals], axis=1)
                             if nx else np.zeros((batch, 1)))
    P = np.ascontiguousarray(np.stack([np.broadcast_to(p_vals[n], (batch,))
                                       for n in prep.parameter_names], axis=1)
                             if prep.parameter_names else np.zeros((batch, 1)))
    check_initial(model, prep.code.parameters, X, P, opts.t0, opts.rtol)
    _check_restitutions(model, prep.parameter_names, P)
    _check_conditions(model, prep.parameter_names, P)
    te = opts.t_eval
    sp_arr = codegen.signal_parameters(signals, len(model.inputs))
    breaks = _breaks(signals, opts.t0, opts.t1, opts.max_steps)
    cb, cb_errors = _callback(model, signals)
    out = np.zeros((batch, te.size, max(nx, 1)))
    status = np.zeros(batch, dtype=np.intc)
    steps = np.full(batch, -1, dtype=np.int64)  # -1 until the member has run (progress)
    m_id = opts.method.id
    run, keep = _run_struct(prep, model, events, opts, np.ascontiguousarray(P[0]), sp_arr, cb,
                            m_id, te, breaks, record=False, signals=signals)

    ng = prep.code.ng
    modes = np.zeros((batch, te.size, max(_NW * ng, 1)))
    ny, nu = prep.code.ny, prep.code.nu
    # outputs that are the states (the default) are not computed or stored a second time
    plain = _outputs_are_states(model) and nu == 0
    ys = out if plain else np.zeros((batch, te.size, max(ny, 1)))
    us = np.zeros((batch, te.size, max(nu, 1)))

    def work(rows):
        lo = int(rows[0])
        mine = build.Run.from_buffer_copy(run)  # each chunk writes its own members' modes
        mine.m_eval = modes[lo:].ctypes.data if ng else None
        prep.lib.dynsim_batch(
            ctypes.byref(mine), rows.size, opts.t0, opts.t1, _ptr(X[lo:]), _ptr(P[lo:]),
            P.shape[1], _ptr(out[lo:]), status[lo:].ctypes.data, steps[lo:].ctypes.data)
        if not plain:  # the chunk's inputs and outputs, in its own thread
            prep.lib.dynsim_signals_batch(
                rows.size, te.size, _ptr(te), _ptr(out[lo:]),
                _ptr(modes[lo:]) if ng else None, _ptr(P[lo:]), P.shape[1], _ptr(sp_arr),
                _cb_ptr(cb), _ptr(us[lo:]), _ptr(ys[lo:]))

    n_workers = workers or min(os.cpu_count() or 1, batch)
    chunks = [c for c in np.array_split(np.arange(batch), min(n_workers, batch)) if c.size]
    t_int = time.perf_counter()
    with (ThreadPoolExecutor(len(chunks)) as pool,
          track("simulate_batch", batch, lambda: np.count_nonzero(steps >= 0), unit="member",
                show=progress, integer=True)):
        interrupted = _interruptibly([lambda c=c: work(c) for c in chunks], keep["stop"],
                                     pool)
    t_done = time.perf_counter()
    codes = [Status(int(s)) for s in status]
    messages = [""] * batch
    suspects = [b for b, s in enumerate(codes) if s.failed]
    if cb_errors and not suspects:
        suspects = list(range(batch))  # an input function failed without stopping a member
    if not interrupted:
        for b in suspects:
            messages[b] = _member_failure(prep, model, events, signals, opts, P[b], X[b],
                                          sp_arr, breaks, m_id, codes[b])
    stats = {"compile_time": prep.compile_time, "compile_cached": prep.cached,
             "integration_time": t_done - t_int, "wall_time": time.perf_counter() - t_start,
             "failed_members": sum(bool(m) for m in messages), "steps": steps}
    summaries = [("input function failed" if messages[b] and not codes[b].failed
                  else codes[b].summary) for b in range(batch)]
    result = BatchTrajectory(te, out[:, :, :nx], model.state_names, model.states,
                             ys[:, :, :ny], model.output_names, us[:, :, :nu],
                             [u.name for u in model.inputs], summaries, stats, messages)
    # a member alone, for its dense output (BatchTrajectory.member)
    result._rerun_member = functools.partial(
        simulate, model, t_span, inputs=inputs, rtol=rtol, atol=atol, method=method,
        events=events, max_steps=max_steps, first_step=first_step, max_step=max_step,
        progress=False)
    result._member_values = (None if x0 is None else dict(x0),
                             None if params is None else dict(params))
    if interrupted or Status.INTERRUPTED in codes:
        raise SimulationInterrupted("the batch was interrupted (Ctrl-C): the result holds "
                                    "the members as far as they got", result)
    if result.failed:
        shown = "; ".join(f"member {b}: {messages[b]}" for b in result.failed[:5])
        more = f"; and {len(result.failed) - 5} more" if len(result.failed) > 5 else ""
        raise SimulationError(f"{len(result.failed)} of {batch} batch members failed: "
                              f"{shown}{more}", result)
    return result


def _outputs_are_states(model) -> bool:
    """Whether the outputs are exactly the states, in order (y = x)."""
    names = list(model.outputs)
    return names == list(model.state_names) and all(
        model.outputs[n] == x for n, x in zip(names, model.x))


def _member_failure(prep, model, events, signals, opts, p, x, sp_arr, breaks, m_id,
                    code) -> str:
    """Why one batch member failed: the member is run again alone (deterministic, with the
    batch's method), which gives the time, the state and the input function's error."""
    try:
        _run_one(prep, model, events, signals, opts, np.ascontiguousarray(p),
                 np.ascontiguousarray(x), sp_arr, breaks, m_id=m_id)
    except SimulationError as exc:
        return str(exc)
    return "" if not code.failed else code.summary


__all__ = ["simulate", "simulate_batch", "Trajectory", "BatchTrajectory", "SimulationError",
           "SimulationInterrupted", "Options"]

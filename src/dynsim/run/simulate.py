"""simulate() and simulate_batch(): compiled integration of a StateSpace, and Trajectory.

The model's C code (see numeric/codegen.py) is generated once per model, events and input
signal shapes, compiled once per distinct source (cached on disk), and the whole
integration loop runs in C: no Python call per step except for inputs given as Python
functions. The methods are listed once, in :mod:`dynsim.numeric.integrators` ("auto",
"RK45", "DOP853", "Radau"); how a run ended, in :mod:`dynsim.numeric.status`.

Options are validated once, into :class:`Options`, by the rules of SciPy's solve_ivp
(scipy/integrate/_ivp/common.py: validate_tol, validate_first_step, validate_max_step):
the same object drives a single run and a batch, so that neither drops an option.

Ctrl-C: the C loop polls a stop flag every step, which SIGINT sets (see :mod:`.interruption`;
a batch's main thread waits for its workers and sets it on KeyboardInterrupt); the run
then returns what it computed, and simulate raises :class:`SimulationInterrupted` (a
KeyboardInterrupt and a SimulationError) whose ``result`` holds that trajectory.

This module holds the results and the runs that make them; their parts are its siblings:
the options (:mod:`.options`), the values given (:mod:`.values`), the compiled model and
its loop's structure (:mod:`.compiled`), what a run recorded (:mod:`.records`), why it
failed (:mod:`.failures`), Ctrl-C (:mod:`.interruption`), a batch's members
(:mod:`.batch`), the exact LTI response (:mod:`.exact`) and the symplectic methods'
checks (:mod:`.symplectic`).
"""

from __future__ import annotations

import ctypes
import functools
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import sympy as sp

from ..analysis.response import step_info
from ..contract.invariants import check_initial
from ..contract.model import contract_of
from ..core.errors import ModelError, SimulationError, SimulationInterrupted
from ..core.events import Event
from ..core.printing import html_table
from ..core.progress import track
from ..numeric import codegen, integrators
from ..numeric.dense import NODES, DenseOutput, DenseOutputError, pieces, sample_times
from ..numeric.status import Status
from ..report.plots import plot_batch, plot_trajectory
from .batch import (
    _batch_options,
    _member_arrays,
    _outputs_are_states,
    _raise_for_members,
    _run_members,
)
from .compiled import (
    _breaks,
    _callback,
    _prepared,
    _ptr,
    _rate_of,
    _rates_at,
    _recorded_points,
    _run_struct,
    _signals_at,
)
from .exact import EXACT, _exact_response
from .failures import _finished, _fixed_failure, _run_failure
from .interruption import _interruptibly
from .options import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    Options,
    RunSettings,
    _dicts,
    _span,
)
from .options import RTOL_FLOOR as RTOL_FLOOR  # (read from here: studies, tests)
from .options import _atol as _atol  # (read from here: studies/sensitivity.py)
from .records import _event_records, _run_stats, _warn_nonfinite_outputs
from .symplectic import _fixed_step, _fixed_steps
from .values import (
    _check_conditions,
    _check_restitutions,
    _events,
    _params_values,
    _signals,
    _x0_values,
)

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




# -------------------------------------------------------------------------------- run ----
def simulate(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
             params: Mapping | None = None, rtol: float = DEFAULT_RTOL, atol=DEFAULT_ATOL,
             method: str = "auto", t_eval=None, events: Sequence[Event] | None = None,
             max_steps: int = DEFAULT_MAX_STEPS, first_step: float | None = None,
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
    settings = RunSettings(rtol=rtol, atol=atol, method=method, t_eval=t_eval,
                           max_steps=max_steps, first_step=first_step, max_step=max_step,
                           events=events, progress=progress, step=step)
    rerun = functools.partial(simulate, model, t_span, x0=x0, inputs=inputs, params=params,
                              **settings.keywords(t_eval=None, progress=False))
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
    opts = settings.validated(model, t_span)
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    x_vals = _x0_values(model, x0)
    if any(_array_like(v) for v in x_vals) or any(_array_like(v)
                                                  for v in dict(params or {}).values()):
        return simulate_batch(model, t_span, x0=x0, inputs=inputs, params=params,
                              **settings.keywords(batch=True))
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


def _array_like(v) -> bool:
    """An array of values (a batch), not one number (plain numbers decided without numpy)."""
    return not isinstance(v, float | int) and np.ndim(v) > 0


def _rerunnable(result: Trajectory, rerun, t_eval) -> Trajectory:
    """``result`` with the means to run it again at other output times (``_rerun``), which
    its dense output, refined plots and exact figures take; ``_grid``: it had t_eval."""
    result._rerun = rerun
    result._grid = t_eval is not None
    result._t_end = _span(rerun.args[1])[1]
    return result


def _simulate_exact(model, t_span, x0, inputs, params, t_eval, events,
                    max_steps) -> Trajectory:
    """``method="expm"``: the exact response of an LTI model to piecewise-constant inputs,
    with no code generation, compilation, step size or tolerance (see
    :mod:`dynsim.numeric.lti`). Without t_eval the states are given at EXACT_POINTS evenly
    spaced times and at every input edge."""
    t_start = time.perf_counter()
    t, xs, us, ys, stats, failure = _exact_response(model, t_span, x0, inputs, params, t_eval,
                                                    events, max_steps, t_start)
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
    h = _fixed_step(model, name, step, events)
    # (the loop's struct wants an adaptive method; the fixed steps ignore its tolerance)
    opts = RunSettings(atol=atol, method="RK45", t_eval=t_eval,
                       max_steps=max_steps).validated(model, t_span)
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    prep = _prepared(model, [], signals, jacobian=False)
    breaks, n_steps = _fixed_steps(model, name, scheme, h, prep, signals, opts)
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
        result.status = status.summary
        message = _fixed_failure(run, keep, model, name)
    return _finished(result, status, interrupted, cb_errors, message,
                     "interrupted (Ctrl-C): the result holds the run so far")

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
    prep.ran(t_done - t_int)
    try:
        result = _collect(run, keep, prep, model, events, te, x, opts.t0, cb)
        status = Status(run.status)
        message = (_run_failure(prep, keep, cb, run, model, events, opts, x, p)
                   if status.failed else "")
    finally:
        prep.lib.dynsim_free(ctypes.byref(run))
    result.stats.update({
        "compile_time": prep.compile_time, "compile_cached": prep.cached,
        "integration_time": t_done - t_int, "wall_time": t_done - t_int,
    })
    return _finished(result, status, interrupted, cb_errors, message,
                     "interrupted (Ctrl-C) as the run ended: it is complete")

def _collect(run, keep, prep, model, events, te, x0, t0, cb) -> Trajectory:
    """The run's result, read back from the loop: its points (and the modes held there),
    the inputs and outputs at them, its events and switches, the work done; the rates at
    its points are had on demand (``_point_rates``, for the dense output's extrema)."""
    nx, ng = len(model.states), prep.code.ng
    t, xs, ms = _recorded_points(run, keep, te, x0, t0, nx, ng)
    ny, nu = prep.code.ny, prep.code.nu
    if nu == 0 and nx and _outputs_are_states(model):  # y = x: no call of the outputs
        us, ys = np.zeros((len(t), 1)), xs.copy()
    else:
        us, ys = _signals_at(prep, keep, cb, t, xs, ms, nx)
    names = model.state_names
    ev_list, switches = _event_records(run, prep, model, events)
    stats = _run_stats(run)
    _warn_nonfinite_outputs(t, xs, ys[:, :ny], model.output_names)
    out = Trajectory(t, xs, names, model.states, ys[:, :ny], model.output_names, us[:, :nu],
                     [u.name for u in model.inputs], ev_list, switches, stats,
                     status=Status(run.status).summary)
    out._point_rates = functools.partial(_rates_at, prep, t, xs, ms, keep, cb, names,
                                         model.output_names)
    return out


def simulate_batch(model, t_span, x0: Mapping | None = None, inputs: Mapping | None = None,
                   params: Mapping | None = None, t_eval=None, rtol: float = DEFAULT_RTOL,
                   atol=DEFAULT_ATOL, method: str = "auto", max_steps: int = DEFAULT_MAX_STEPS,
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
    settings = RunSettings(rtol=rtol, atol=atol, method=method, t_eval=t_eval,
                           max_steps=max_steps, first_step=first_step, max_step=max_step,
                           events=events)
    opts = _batch_options(settings.validated(model, t_span), workers)
    signals = _signals(model, inputs, (opts.t0, opts.t1))
    prep = _prepared(model, events, signals, jacobian=opts.method.uses_jacobian)
    X, P = _member_arrays(model, prep, x0, params, opts)
    ran = _run_members(prep, model, events, signals, opts, X, P, workers, progress)
    codes = [Status(int(s)) for s in ran.status]
    messages = _member_messages(prep, model, events, signals, opts, X, P, ran, codes)
    stats = {"compile_time": prep.compile_time, "compile_cached": prep.cached,
             "integration_time": ran.t_done - ran.t_int,
             "wall_time": time.perf_counter() - t_start,
             "failed_members": sum(bool(m) for m in messages), "steps": ran.steps}
    summaries = [("input function failed" if messages[b] and not codes[b].failed
                  else codes[b].summary) for b in range(len(codes))]
    nx, ny, nu = len(model.states), prep.code.ny, prep.code.nu
    result = BatchTrajectory(opts.t_eval, ran.out[:, :, :nx], model.state_names, model.states,
                             ran.ys[:, :, :ny], model.output_names, ran.us[:, :, :nu],
                             [u.name for u in model.inputs], summaries, stats, messages)
    # a member alone, for its dense output (BatchTrajectory.member)
    result._rerun_member = functools.partial(simulate, model, t_span, inputs=inputs,
                                             **settings.keywords(t_eval=None, progress=False))
    result._member_values = (None if x0 is None else dict(x0),
                             None if params is None else dict(params))
    _raise_for_members(result, codes, ran.interrupted)
    return result


def _member_messages(prep, model, events, signals, opts, X, P, ran, codes) -> list[str]:
    """Why each member failed ("" for none): each failed member is run again alone; when
    an input function failed without stopping a member, every member is. None after
    Ctrl-C."""
    batch = len(codes)
    messages = [""] * batch
    suspects = [b for b, s in enumerate(codes) if s.failed]
    if ran.cb_errors and not suspects:
        suspects = list(range(batch))  # an input function failed without stopping a member
    if not ran.interrupted:
        for b in suspects:
            messages[b] = _member_failure(prep, model, events, signals, opts, P[b], X[b],
                                          ran.sp_arr, ran.breaks, ran.m_id, codes[b])
    return messages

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

"""The options of a run, validated once into :class:`Options` by the rules of SciPy's
solve_ivp (scipy/integrate/_ivp/common.py: validate_tol, validate_first_step,
validate_max_step): the time span, the relative and per-state absolute tolerances, the
method, the output times, the step bounds; one object drives a single run and a batch.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..core.errors import ModelError
from ..numeric import integrators
from ..numeric.integrators import Integrator

#: rtol below this is raised to it, with a warning (SciPy's floor: 100 machine epsilons).
RTOL_FLOOR = 100 * np.finfo(float).eps


#: the defaults of every run option, stated once (simulate, simulate_batch, sensitivities)
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-9
DEFAULT_MAX_STEPS = 1_000_000


@dataclass(frozen=True)
class RunSettings:
    """A run's options as the user gives them (the keywords of ``simulate`` and
    ``simulate_batch``), gathered once at the API's edge and carried whole: the rerun of a
    run for its dense output, a run handed over to a batch and a batch member run alone
    take them as they are, and :meth:`validated` is the :class:`Options` the compiled
    loop reads (through the Run struct)."""

    rtol: float = DEFAULT_RTOL
    atol: object = DEFAULT_ATOL
    method: object = "auto"
    t_eval: object = None
    max_steps: int = DEFAULT_MAX_STEPS
    first_step: float | None = None
    max_step: float | None = None
    events: object = None
    progress: object = None
    step: float | None = None  # (the symplectic methods' fixed step; simulate only)

    def keywords(self, batch: bool = False, **changes) -> dict:
        """The settings as keywords of ``simulate`` (``batch``: of ``simulate_batch``,
        which takes no step), with ``changes`` applied."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        if batch:
            out.pop("step")
        return {**out, **changes}

    def validated(self, model, t_span) -> Options:
        """The options checked in the user's terms (:func:`_options`), once per model and
        option set: a run repeated with the same plain options (numbers and names, no
        t_eval array) reuses the Options its first call validated (issue 26 item 3)."""
        key = _plain_key(t_span, self.rtol, self.atol, self.method, self.t_eval,
                         self.max_steps, self.first_step, self.max_step)
        memo = model.cache.setdefault("validated options", {})
        if key is not None and key in memo:
            return memo[key]
        opts = _options(model, t_span, self.rtol, self.atol, self.method, self.t_eval,
                        self.max_steps, self.first_step, self.max_step)
        # (a raised rtol warns on every call; the memo stays small)
        if key is not None and opts.rtol == self.rtol and len(memo) < _VALIDATED_SETS:
            memo[key] = opts
        return opts


#: option sets whose Options a model keeps (in its contract's cache), validated once
_VALIDATED_SETS = 64
_PLAIN = (int, float, str, type(None))


def _plain_key(*values) -> tuple | None:
    """The options as a key when every one is a plain number, name or None (a pair for
    t_span), each with its type (1 and True and 1.0 validate differently); None otherwise
    (arrays, dicts and sequences are validated on every call)."""
    key = []
    for v in values:
        if type(v) is tuple and len(v) == 2 and all(type(a) in _PLAIN for a in v):
            key.append((tuple, tuple(type(a) for a in v), v))
        elif type(v) in _PLAIN:
            key.append((type(v), v.hex() if type(v) is float else v))
        else:
            return None
    return tuple(key)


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

"""The plan of a sweep: which values are fixed and which swept (its axes: lists of values,
or scipy.stats distributions for design="random"), the member table (every member's
swept values: the grid's combinations, the lists zipped, or n seeded draws), and the
metrics and saved names, checked against the model; a :class:`Plan` holds it all for a
worker (picklable).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..contract.model import key_name
from ..core.errors import ModelError
from . import metrics as _metrics


@dataclass
class _Axis:
    name: str                 # the parameter's or state's name
    target: str               # "params" or "x0"
    key: object               # the user's key
    values: np.ndarray | None = None
    dist: object | None = None


@dataclass
class Plan:
    """Everything a worker needs to run a chunk: the model, the fixed values, the member
    table (the swept values, member by member) and the options. Picklable."""

    model: object
    fixed_params: dict
    fixed_x0: dict
    inputs: dict
    axes: list
    table: dict                       # axis name -> (n_members,) values
    t_span: tuple
    t_eval: np.ndarray
    options: dict
    metrics: dict                     # result name -> Metric or callable
    save: list                        # names whose trajectories are kept at t_eval
    design: str
    shape: tuple                      # grid shape, or (n,)
    seed: object = None
    n: int = 0
    chunk: int = 0                    # members per chunk
    chunks: list = field(default_factory=list)  # (lo, hi) of each chunk

    def member_values(self, b: int) -> dict:
        return {a.name: float(self.table[a.name][b]) for a in self.axes}


def _distribution(name: str, spec):
    """A frozen scipy.stats distribution from one, or from ("norm", loc, scale, ...) /
    {"dist": "norm", "loc": ..., "scale": ...}."""
    from scipy import stats
    if hasattr(spec, "rvs") and hasattr(spec, "dist"):
        return spec
    if isinstance(spec, Mapping) and "dist" in spec:
        dist, args, kwargs = spec["dist"], (), {k: v for k, v in spec.items() if k != "dist"}
    elif isinstance(spec, tuple) and spec and isinstance(spec[0], str):
        dist, args, kwargs = spec[0], spec[1:], {}
    else:
        raise ModelError(
            f"sweep: design='random' draws {name} from a distribution, but {spec!r} is not "
            "one: give a scipy.stats distribution (stats.norm(1, 0.1)) or its name and "
            "arguments, (\"norm\", 1, 0.1)")
    family = getattr(stats, str(dist), None)
    if not isinstance(family, stats.rv_continuous | stats.rv_discrete):
        names = [n for n in dir(stats) if isinstance(getattr(stats, n),
                                                     stats.rv_continuous | stats.rv_discrete)]
        close = difflib.get_close_matches(str(dist), names, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ModelError(f"sweep: {name} is drawn from {dist!r}, which is not a scipy.stats "
                         f"distribution{hint}")
    try:
        return family(*args, **kwargs)
    except TypeError as exc:
        raise ModelError(f"sweep: the distribution {dist}{tuple(args)} of {name}: {exc}") \
            from None


def _is_varied(value) -> bool:
    if hasattr(value, "rvs") or (isinstance(value, tuple) and value
                                 and isinstance(value[0], str)):
        return True
    if isinstance(value, Mapping):
        return "dist" in value
    if isinstance(value, str | bytes):
        return False
    return np.ndim(value) > 0


def _axes(model, params: Mapping, x0: Mapping, design: str):
    """Split the given values into fixed ones and axes; unknown names are errors."""
    known = {"params": {p.name for p in model.parameters}, "x0": set(model.state_names)}
    kinds = {"params": "a parameter", "x0": "a state"}
    fixed = {"params": {}, "x0": {}}
    axes = []
    for target, given in (("params", params), ("x0", x0)):
        if given is None:
            continue
        if not isinstance(given, Mapping):
            raise ModelError(f"sweep: {target} must be a dict keyed by name, not a "
                             f"{type(given).__name__}")
        for key, value in given.items():
            name = key_name(key)
            if name not in known[target]:
                close = difflib.get_close_matches(name, sorted(known[target]), n=2)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise ModelError(
                    f"sweep: {target} gives {name!r}, which is not {kinds[target]} of the "
                    f"model{hint}; its {'parameters' if target == 'params' else 'states'} "
                    f"are {', '.join(sorted(known[target])) or 'none'}")
            if not _is_varied(value):
                fixed[target][key] = value
                continue
            if design == "random":
                axes.append(_Axis(name, target, key, dist=_distribution(name, value)))
                continue
            if hasattr(value, "rvs") or isinstance(value, Mapping) or (
                    isinstance(value, tuple) and value and isinstance(value[0], str)):
                raise ModelError(f"sweep: {name} is a distribution; design={design!r} "
                                 "takes lists of values: use design='random' with n=")
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 1 or arr.size == 0:
                raise ModelError(f"sweep: the values of {name} must be a non-empty 1-D list,"
                                 f" not of shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ModelError(f"sweep: {name}[{bad}] is {arr[bad]}: give finite values")
            axes.append(_Axis(name, target, key, values=arr))
    if not axes:
        raise ModelError("sweep: nothing is swept: give a list of values (or, with "
                         "design='random', a distribution) for a parameter or state")
    if len({a.name for a in axes}) < len(axes):
        raise ModelError("sweep: a name is swept twice (as a symbol and by its name?)")
    return fixed, axes


def _table(axes, design: str, n, seed) -> tuple[dict, tuple]:
    """The member table: each axis's value for every member, and the result's shape."""
    if design == "grid":
        shape = tuple(a.values.size for a in axes)
        grids = np.meshgrid(*[a.values for a in axes], indexing="ij")
        return {a.name: g.reshape(-1) for a, g in zip(axes, grids)}, shape
    if design == "zip":
        sizes = {a.name: a.values.size for a in axes}
        if len(set(sizes.values())) > 1:
            raise ModelError("sweep: design='zip' takes lists of one length; "
                             + ", ".join(f"{k} has {v}" for k, v in sizes.items()))
        return {a.name: a.values for a in axes}, (next(iter(sizes.values())),)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ModelError(f"sweep: design='random' needs n, the number of draws (a positive "
                         f"whole number), not {n!r}")
    rng = np.random.default_rng(seed)
    table = {}
    for a in axes:
        draws = np.asarray(a.dist.rvs(size=int(n), random_state=rng), dtype=float)
        if not np.all(np.isfinite(draws)):
            raise ModelError(f"sweep: the distribution of {a.name} drew a non-finite value")
        table[a.name] = draws
    return table, (int(n),)


def _metrics_of(metrics, save) -> tuple[dict, list]:
    if metrics is None:
        metrics = {}
    if isinstance(metrics, _metrics.Metric) or callable(metrics) and not isinstance(
            metrics, Mapping):
        metrics = [metrics]
    if isinstance(metrics, list | tuple):
        out = {}
        for m in metrics:
            if not isinstance(m, _metrics.Metric):
                raise ModelError(f"sweep: a metric in a list must be a dynsim.run.metrics metric"
                                 f" (final('x'), peak('x'), ...); name a function metric in"
                                 f" a dict: metrics={{'mine': f}} (got {m!r})")
            if m.result_name in out:
                raise ModelError(f"sweep: the metrics {out[m.result_name]} and {m} are both "
                                 f"named {m.result_name!r}: give one of them label=")
            out[m.result_name] = m
        metrics = out
    if not isinstance(metrics, Mapping):
        raise ModelError(f"sweep: metrics must be a dict name -> metric, or a list of "
                         f"dynsim.metrics metrics, not {type(metrics).__name__}")
    for name, m in metrics.items():
        if not isinstance(name, str) or not name.isidentifier():
            legal = re.sub(r"_+", "_", re.sub(r"\W", "_", str(name))).strip("_") or "value"
            raise ModelError(f"sweep: the metric name {name!r} must be an identifier (it "
                             f"names a variable of the dataset), e.g. {legal!r}")
        if not (isinstance(m, _metrics.Metric) or callable(m)):
            raise ModelError(f"sweep: the metric {name} is {m!r}, neither a dynsim.run.metrics "
                             "metric nor a function of a Trajectory")
    save = [key_name(s) for s in (save or [])]
    if not metrics and not save:
        raise ModelError("sweep: give metrics= (e.g. [ds.metrics.final('x')]) or save= "
                         "(names whose trajectories to keep); otherwise nothing is kept")
    return dict(metrics), save


def _check_names(model, metrics: dict, save: list) -> None:
    known = [*model.state_names, *model.output_names, *(u.name for u in model.inputs)]
    for label, name in [*((f"metric {k}", m.name) for k, m in metrics.items()
                          if isinstance(m, _metrics.Metric)), *(("save", s) for s in save)]:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=2)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ModelError(f"sweep: {label} reads {name!r}, which is not a state, output "
                             f"or input of the model{hint}; those are {', '.join(known)}")

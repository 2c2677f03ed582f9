"""Parameter sweeps and Monte Carlo studies: many runs of one model, with their bookkeeping.

``sweep(model, params=..., x0=..., metrics=..., design=...)`` runs one simulation per
member and returns an ``xarray.Dataset`` of the metrics (:mod:`dynsim.run.metrics`):

- **Designs.** ``"grid"``: every combination of the listed values (the result has one
  dimension per swept name, in the order given, with the values as coordinates);
  ``"zip"``: the i-th values of every list together (one ``member`` dimension); ``"random"``:
  ``n`` draws from ``scipy.stats`` distributions (frozen, ``stats.norm(1, 0.1)``, or by
  name, ``("norm", 1, 0.1)``) with a ``seed`` (numpy's default_rng), one ``member``
  dimension with the drawn values as coordinates. A scalar is the same for every member.
- **Chunks.** The members are cut into chunks of bounded memory (each chunk's output arrays
  below CHUNK_BYTES), and each chunk is one ``simulate_batch`` call: the compiled loop over
  its members, in threads.
- **Backends.** ``None`` (this process: each chunk on every core in threads),
  ``"processes"`` (a local process pool, one core each), ``"dask"`` (a ``LocalCluster`` of
  one single-threaded worker per core) or a ``dask.distributed.Client``. A worker receives
  the pickled model, whose compiled library it loads from its cache or rebuilds under the
  same cache key (the key is the generated code's hash), so every worker runs the same
  code. Dask recomputes the chunks of a worker that dies on another one.
- **Store.** ``store="sweep.zarr"`` writes each finished chunk as it completes (its values,
  status and messages, then their digest, so a crash between the two recomputes only that
  chunk). Running the same sweep again with the same store reads the finished chunks and
  computes only the rest; a store of another sweep (another model, design, metric or
  option: its fingerprint) is refused. A stored chunk that does not read back to its
  digest (a file lost, cut or changed) is computed again, never trusted (see _Store).
- **Progress.** ``progress=`` means what it means in ``simulate``: a bar (None, True) or
  none (False), or a function f, here called as f(members_done, members) after each chunk;
  a KeyboardInterrupt from it (or Ctrl-C) stops the sweep with the finished chunks stored.
- **Scripts.** The process backends spawn workers that import the main script again: a
  script runs them under ``if __name__ == "__main__":`` (a sweep outside it is refused).
- **Failures.** A member that fails has NaN metrics, ``status`` and ``message`` say why, and
  a ``SweepWarning`` names each failed member with its index, its swept values and the
  message. The result is never NaN without a reason beside it.

The dataset's attributes: the model's hash (of its equations), dynsim's version, the
tolerances, method, span, design, seed, and the chunks computed and reused.
"""

from __future__ import annotations

import ast
import difflib
import hashlib
import json
import linecache
import multiprocessing
import multiprocessing.spawn
import os
import pickle
import re
import sys
import warnings
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np

from ..contract.model import contract_of, key_name
from ..core.errors import ModelError, StoreError, SweepWarning
from ..core.progress import check_progress, track
from ..version import __version__
from . import metrics as _metrics
from .simulate import BatchTrajectory, SimulationError, SimulationInterrupted, simulate_batch

DESIGNS = ("grid", "zip", "random")
#: A chunk's arrays (states, outputs and inputs at the output times) stay below this.
CHUNK_BYTES = 64 * 2**20
#: and a chunk holds at most this many members (progress and balance across workers)
MAX_CHUNK = 4096
#: the output grid of metrics that need one, when t_eval is not given
GRID_POINTS = 201


# ------------------------------------------------------------------------- the plan --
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


# -------------------------------------------------------------------- one chunk --
def run_chunk(plan: Plan, lo: int, hi: int, workers: int | None = None) -> dict:
    """Simulate members lo..hi-1 of the plan and reduce them to their metrics; the result
    holds numpy arrays only (it crosses processes): each metric's values, the status and
    message of each member, and the saved trajectories."""
    params = dict(plan.fixed_params)
    x0 = dict(plan.fixed_x0)
    for a in plan.axes:
        (params if a.target == "params" else x0)[a.key] = plan.table[a.name][lo:hi]
    try:
        res = simulate_batch(plan.model, plan.t_span, x0=x0, inputs=plan.inputs,
                             params=params, t_eval=plan.t_eval, workers=workers,
                             **plan.options)
    except SimulationInterrupted:
        raise  # (Ctrl-C: the chunk is not finished, and must not be stored as if it were)
    except SimulationError as exc:
        res = exc.result
        if not isinstance(res, BatchTrajectory):
            raise
    failed = np.zeros(hi - lo, dtype=bool)
    failed[res.failed] = True
    out = {"status": np.array(res.status, dtype=object),
           "message": np.array(res.messages, dtype=object)}
    members = {}
    for name, m in plan.metrics.items():
        if isinstance(m, _metrics.Metric) and not m.needs_dense and \
                res.t[-1] == plan.t_span[1]:
            values = res[m.name][:, -1].copy()  # the solver's own states at t_end
        else:  # a built-in one read off each member's dense output, or a function of it
            values = np.full(hi - lo, np.nan)
            for b in np.flatnonzero(~failed):
                if b not in members:  # (one member, one dense output, for every metric)
                    members[b] = res.member(b)
                try:
                    values[b] = float(m(members[b]))
                except Exception as exc:
                    member = lo + b
                    raise ModelError(
                        f"sweep: the metric {name} failed on member {member} "
                        f"({_show_values(plan.member_values(member))}): "
                        f"{type(exc).__name__}: {exc}") from exc
        values = np.asarray(values, dtype=float).copy()
        values[failed] = np.nan
        out[f"metric:{name}"] = values
    for s in plan.save:
        out[f"save:{s}"] = np.asarray(res[s], dtype=float)
    return out


def _show_values(values: Mapping) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items())


# ------------------------------------------------------------------- the store --
#: The store's layout. Version 2 keeps each member's status and message in arrays chunked
#: with the metrics and a digest per chunk; version 1 (a done flag per chunk, the notes in
#: one attribute) could not tell a lost chunk from a finished one, and is refused by name.
STORE_LAYOUT = 2


class _Store:
    """A zarr group holding a sweep's results, chunk by chunk, and its fingerprint.

    Per member: ``metric:<name>`` (float64), ``save:<name>`` (float64, member x time),
    ``status`` and ``message`` (strings), all cut into the sweep's chunks, so that a chunk of
    the sweep is one file of each array. Per chunk: ``digest``, the SHA-256 of the chunk's
    values, status and messages, its members and the sweep's fingerprint, written after
    them. A chunk is reused only if every array of it reads back and hashes to its digest;
    one whose file was lost (it would read as the fill value, NaN), truncated, overwritten
    or left half-written by a crash is computed again, with a SweepWarning that says so. A
    digest of zeros is a chunk not finished. The group's attributes hold the fingerprint
    and the layout; a group whose metadata cannot be read is reported as damaged
    (StoreError), never guessed at.
    """

    def __init__(self, path, plan: Plan, fingerprint: str):
        try:
            import zarr
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError("sweep(store=...) needs zarr: pip install 'dynsim[sweep]'") \
                from exc
        self.path = os.fspath(path)
        self.fingerprint = fingerprint
        self.damaged: list[str] = []
        if os.path.lexists(self.path) and not os.path.isdir(self.path):
            raise ModelError(f"sweep: the store {self.path} exists and is not a folder (a "
                             "store is a folder that zarr writes): give a new path")
        meta = os.path.join(self.path, "zarr.json")
        listed = set(os.listdir(self.path)) if os.path.isdir(self.path) else set()
        if listed and not os.path.exists(meta):
            if listed & {"digest", "done", "status"}:
                raise self._error("its group metadata (zarr.json) is missing")
            raise ModelError(f"sweep: {self.path} exists and is not a sweep's store (a "
                             "folder of other files): give a new path")
        self.fresh = fresh = not os.path.exists(meta)
        try:
            self.group = zarr.open_group(self.path, mode="a")
            attrs = dict(self.group.attrs)
        except Exception as exc:  # (JSONDecodeError, zarr's metadata errors, OSError, ...)
            if fresh:
                raise StoreError(f"sweep: the store {self.path} cannot be made: "
                                 f"{type(exc).__name__}: {exc}") from exc
            raise self._error("its group metadata (zarr.json) cannot be read", exc) from exc
        if not fresh and attrs.get("fingerprint") is None and not list(self.group.keys()):
            # (an empty group: another process running this sweep has just made it, or one
            # was stopped right after making it)
            self.fresh = fresh = True
        if not fresh and attrs.get("fingerprint") is None:
            raise ModelError(f"sweep: {self.path} exists and is not a sweep's store (it "
                             "has no sweep fingerprint; if it was one, its metadata is "
                             "damaged): remove it or give a new path")
        if not fresh and attrs.get("layout") != STORE_LAYOUT:
            raise ModelError(f"sweep: the store {self.path} was written by an earlier "
                             "dynsim, whose layout cannot verify its chunks: remove it (its "
                             "results are computed again) or give a new path")
        if not fresh and attrs["fingerprint"] != fingerprint:
            raise ModelError(
                f"sweep: the store {self.path} holds another sweep (another model, "
                "design, values, metric or option): remove it or give another store")
        if fresh:
            # (the attributes first: arrays missing below them are recreated, not refused)
            try:
                self.group.attrs.update({"fingerprint": fingerprint, "layout": STORE_LAYOUT})
            except OSError as exc:
                raise StoreError(f"sweep: the store {self.path} cannot be made: "
                                 f"{exc.strerror or exc}") from exc
        n, k, size = plan.n, len(plan.chunks), max(1, plan.chunk)
        self.specs = {f"metric:{m}": ((n,), "f8", (size,), np.nan) for m in plan.metrics}
        self.specs.update({f"save:{s}": ((n, plan.t_eval.size), "f8",
                                         (size, plan.t_eval.size), np.nan)
                           for s in plan.save})
        self.specs.update({"status": ((n,), str, (size,), ""),
                           "message": ((n,), str, (size,), ""),
                           "digest": ((k, 32), "u1", (1, 32), 0)})
        self.arrays = {name: self._array(name, *spec) for name, spec in self.specs.items()}
        self.digests = self._digests(k)

    def _error(self, what: str, exc: BaseException | None = None) -> StoreError:
        why = f" ({type(exc).__name__}: {exc})" if exc is not None else ""
        return StoreError(f"sweep: the store {self.path} is damaged: {what}{why}. Delete it "
                          "(rm -r) and run the sweep again: every member is computed anew")

    def _array(self, name, shape, dtype, chunks, fill):
        """The array ``name`` as the plan needs it. In a store that existed, one that is
        missing, unreadable or of another shape is damage: it is made anew (its chunks then
        fail their digests and are computed again, or, if only its metadata was lost, the
        chunk files left pass them)."""
        from zarr.errors import ContainsArrayError  # (zarr is optional: see __init__)
        try:
            arr = self.group[name]
            if arr.shape == shape and arr.chunks == chunks and (
                    arr.dtype.kind == "T" if dtype is str else arr.dtype == np.dtype(dtype)):
                return arr
            why, replace = (f"has shape {arr.shape}, chunks {arr.chunks}, type {arr.dtype}",
                            True)
        except KeyError:
            why, replace = "is missing", False
        except Exception as exc:  # (zarr raises JSONDecodeError, ValueError, ... by case)
            why, replace = f"cannot be read ({type(exc).__name__}: {exc})", True
        if not self.fresh:
            self.damaged.append(f"the array {name} {why}: made anew")
        try:
            return self.group.create_array(name, shape=shape, dtype=dtype, chunks=chunks,
                                           fill_value=fill, overwrite=replace)
        except ContainsArrayError:  # (made by another process running the same sweep)
            return self.group[name]
        except Exception as exc:
            if self.fresh:
                raise StoreError(f"sweep: the store {self.path} cannot be made (its array "
                                 f"{name}): {type(exc).__name__}: {exc}") from exc
            raise self._error(f"its array {name} cannot be made anew", exc) from exc

    def _digests(self, k: int) -> np.ndarray:
        """Each chunk's stored digest; zeros where none was written or it cannot be read."""
        arr = self.arrays["digest"]
        try:
            return np.asarray(arr[:], dtype=np.uint8)
        except Exception:  # (one damaged digest chunk: read them one by one)
            out = np.zeros((k, 32), dtype=np.uint8)
            for i in range(k):
                try:
                    out[i] = arr[i]
                except Exception as exc:
                    self.damaged.append(f"the digest of chunk {i} cannot be read "
                                        f"({type(exc).__name__})")
            return out

    def _value_keys(self) -> list[str]:
        return [key for key in self.specs if key.startswith(("metric:", "save:"))]

    def digest(self, k: int, lo: int, hi: int, out: dict) -> np.ndarray:
        """SHA-256 of chunk k's values (NaN in one bit pattern), status and messages, of its
        members lo..hi-1 and of the sweep's fingerprint."""
        h = hashlib.sha256(f"{self.fingerprint}:{k}:{lo}:{hi}".encode())
        for key in self._value_keys():
            v = np.asarray(out[key], dtype="<f8")
            h.update(key.encode())
            h.update(np.where(np.isnan(v), np.nan, v).astype("<f8").tobytes())
        h.update(json.dumps([[str(s) for s in out["status"]],
                             [str(m) for m in out["message"]]]).encode())
        return np.frombuffer(h.digest(), dtype=np.uint8)

    def write(self, k: int, lo: int, hi: int, out: dict) -> None:
        try:
            for key in self._value_keys():
                self.arrays[key][lo:hi] = out[key]
            for key in ("status", "message"):
                self.arrays[key][lo:hi] = np.asarray([str(s) for s in out[key]], dtype=object)
            digest = self.digest(k, lo, hi, out)
            self.arrays["digest"][k] = digest  # last: see the class
        except OSError as exc:
            raise StoreError(
                f"sweep: the store {self.path} could not be written (chunk {k}, members "
                f"{lo} to {hi - 1}): {exc.strerror or exc}. The chunks finished before it "
                "are stored: make room (or fix the folder) and run the same call again to "
                "resume") from exc
        self.digests[k] = digest

    def read(self, k: int, lo: int, hi: int) -> dict | None:
        """Chunk k as stored, if it is finished and its digest holds; else None (and the
        reason is kept for the warning)."""
        want = self.digests[k]
        if not want.any():
            return None
        where = f"chunk {k} (members {lo} to {hi - 1})"
        try:
            out = {key: np.asarray(self.arrays[key][lo:hi], dtype=float)
                   for key in self._value_keys()}
            for key in ("status", "message"):
                out[key] = np.asarray(self.arrays[key][lo:hi]).astype(object)
        except Exception as exc:  # (a truncated or overwritten file: zstd's RuntimeError)
            self.damaged.append(f"{where} cannot be read ({type(exc).__name__}: {exc})")
            return None
        if not np.array_equal(self.digest(k, lo, hi, out), want):
            self.damaged.append(f"{where} does not match the digest written with it (a "
                                "file lost or changed)")
            return None
        return out

    def warn_damage(self) -> None:
        if self.damaged:
            shown = "; ".join(self.damaged[:5])
            more = f"; and {len(self.damaged) - 5} more" if len(self.damaged) > 5 else ""
            warnings.warn(f"sweep: the store {self.path} was damaged: {shown}{more}. What did "
                          "not verify is computed again (nothing damaged is reused)",
                          SweepWarning, stacklevel=3)


# -------------------------------------------------------------------- the sweep --
def sweep(model, params: Mapping | None = None, x0: Mapping | None = None,
          inputs: Mapping | None = None, t_end=None, metrics=None, design: str = "grid",
          n: int | None = None, seed=None, t_eval=None, save=None, backend=None,
          chunk: int | None = None, store=None, quiet: bool = False,
          progress: bool | Callable | None = None, **options):
    """Simulate ``model`` once per member of the design and reduce each run to ``metrics``;
    the result is an ``xarray.Dataset`` (see the module docstring).

    params, x0: values per name; a list (grid, zip) or a distribution (random) is swept, a
    scalar fixed. inputs: the signals, shared. t_end: the end time, or (t0, t_end).
    metrics: a dict name -> metric (``dynsim.run.metrics.final('x')``, ..., or a function of a
    Trajectory), or a list of built-in metrics (named "<kind>_<variable>" made an identifier,
    final('plant.theta') as final_plant_theta, or by their label=); every metric is read off
    each member's dense output (the member run again alone), never off t_eval. save: names
    whose trajectories at t_eval are kept (a "time" dimension). backend: None, "processes",
    "dask" or a dask.distributed.Client. chunk: members per chunk (default: bounded memory).
    store: a zarr path for persistence and resume. progress: as in :func:`simulate`: None
    a bar of the members done once the sweep has taken 2 s, True at once, False none, or a
    function f(done, total) called instead of a bar, here after each chunk in this process
    (a KeyboardInterrupt from it stops the sweep). quiet=True is progress=False. Other
    keywords (rtol, atol, method, max_steps, ...) go to
    :func:`dynsim.run.simulate.simulate_batch`.
    """
    try:
        import xarray as xr
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("sweep() needs xarray: pip install 'dynsim[sweep]'") from exc
    contract = contract_of(model)
    if design not in DESIGNS:
        raise ModelError(f"sweep: design={design!r}; it is one of {', '.join(DESIGNS)}")
    if design != "random" and (n is not None or seed is not None):
        raise ModelError(f"sweep: n and seed belong to design='random', not {design!r}")
    if t_end is None:
        raise ModelError("sweep: give t_end, the end time (or (t0, t_end))")
    if "workers" in options:
        raise ModelError("sweep: the backend sets the workers; give backend= instead")
    check_progress(progress, "sweep")
    report = progress if callable(progress) else None
    bar = False if quiet or report is not None else progress
    fixed, axes = _axes(contract, params or {}, x0 or {}, design)
    table, shape = _table(axes, design, n, seed)
    metrics, save = _metrics_of(metrics, save)
    _check_names(contract, metrics, save)
    t_span = (0.0, float(t_end)) if np.ndim(t_end) == 0 else tuple(map(float, t_end))
    # the built-in metrics are read off each member's dense output, and need no grid
    needs_grid = bool(save) or any(not isinstance(m, _metrics.Metric)
                                   for m in metrics.values())
    if t_eval is None:
        t_eval = (np.linspace(t_span[0], t_span[1], GRID_POINTS) if needs_grid
                  else np.array(t_span))
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    n_members = int(np.prod(shape))
    plan = Plan(model=model, fixed_params=fixed["params"], fixed_x0=fixed["x0"],
                inputs=dict(inputs or {}), axes=axes, table=table, t_span=t_span,
                t_eval=t_eval, options=dict(options), metrics=metrics, save=save,
                design=design, shape=shape, seed=seed, n=n_members)
    width = len(contract.states) + len(contract.outputs) + len(contract.inputs)
    per_member = max(1, t_eval.size * width * 8 * 2)  # (the batch's arrays and a copy)
    plan.chunk = int(chunk) if chunk else max(1, min(MAX_CHUNK, CHUNK_BYTES // per_member))
    if plan.chunk < 1:
        raise ModelError(f"sweep: chunk = {chunk!r} must be a positive whole number")
    plan.chunks = [(lo, min(lo + plan.chunk, n_members))
                   for lo in range(0, n_members, plan.chunk)]
    fingerprint = _fingerprint(contract, plan)
    st = _Store(store, plan, fingerprint) if store is not None else None
    results: dict[int, dict] = {}
    reused = 0
    if st is not None:
        for k, (lo, hi) in enumerate(plan.chunks):
            out = st.read(k, lo, hi)
            if out is not None:
                results[k] = out
                reused += 1
        st.warn_damage()
    todo = [k for k in range(len(plan.chunks)) if k not in results]
    done_members = [sum(hi - lo for k, (lo, hi) in enumerate(plan.chunks) if k in results)]

    def finished(k, out):
        lo, hi = plan.chunks[k]
        if st is not None:
            st.write(k, lo, hi, out)
        results[k] = out
        done_members[0] += hi - lo
        if report is not None:
            report(done_members[0], n_members)

    with track("sweep", n_members, lambda: done_members[0], unit="member", show=bar,
               integer=True):
        _execute(plan, todo, finished, backend)
    return _dataset(xr, plan, results, contract, fingerprint, len(todo), reused)


def _fingerprint(contract, plan: Plan) -> str:
    h = hashlib.sha256()
    h.update(model_hash(contract).encode())
    for a in plan.axes:
        h.update(f"{a.name}:{a.target}".encode())
        h.update(np.ascontiguousarray(plan.table[a.name]).tobytes())
    h.update(json.dumps({"fixed_params": {key_name(k): repr(v) for k, v in
                                          plan.fixed_params.items()},
                         "fixed_x0": {key_name(k): repr(v) for k, v in plan.fixed_x0.items()},
                         "inputs": {key_name(k): repr(v) for k, v in plan.inputs.items()},
                         "options": {k: repr(v) for k, v in plan.options.items()},
                         "metrics": {k: repr(m) if isinstance(m, _metrics.Metric) else
                                     getattr(m, "__qualname__", repr(m))
                                     for k, m in plan.metrics.items()},
                         "figures": "dense output",  # (not the grid's, as before)
                         "save": plan.save, "t_span": plan.t_span, "chunk": plan.chunk,
                         "design": plan.design, "shape": plan.shape},
                        sort_keys=True).encode())
    h.update(plan.t_eval.tobytes())
    return h.hexdigest()[:32]


def model_hash(contract) -> str:
    """A hash of a model's equations (E, phi, outputs, states, inputs): the same model
    gives the same hash in every process."""
    h = hashlib.sha256()
    for part in (contract.state_names, [u.name for u in contract.inputs],
                 [str(e) for e in contract.phi],
                 [(i, j, str(e)) for i, j, e in contract.E.entries()],
                 sorted((k, str(v)) for k, v in contract.outputs.items())):
        h.update(repr(part).encode())
    return h.hexdigest()[:16]


# ------------------------------------------------------------------- backends --
def _execute(plan: Plan, todo: list, finished, backend) -> None:
    if not todo:
        return
    if backend is None or backend in ("threads", "serial"):
        for k in todo:
            lo, hi = plan.chunks[k]
            finished(k, run_chunk(plan, lo, hi))
        return
    if backend == "processes":
        _refuse_unguarded_main(backend)
        _processes(plan, todo, finished)
        return
    if backend == "dask" or _is_client(backend):
        if backend == "dask":
            _refuse_unguarded_main(backend)
        _dask(plan, todo, finished, backend)
        return
    raise ModelError(f"sweep: backend={backend!r}; it is None (this process), 'processes', "
                     "'dask' or a dask.distributed.Client")


def _refuse_unguarded_main(backend: str) -> None:
    """Refuse, before any process starts, a sweep at the top level of a script that the
    spawned workers would run again.

    A spawned worker (the process pool, a LocalCluster's) imports the main script as
    ``__mp_main__`` to find what the pickles name there; a sweep at the script's top level
    then starts again in every worker, which multiprocessing stops during its start-up, and
    the pool breaks (BrokenProcessPool, "Nanny failed to start") after pages of tracebacks.
    The script's own frame says at which line it called the sweep; the call is refused
    unless that line lies under an ``if`` that tests ``__name__`` (the guard). Nothing is
    refused where the workers do not run the main module (Jupyter, ``python -c``, ``-m
    package``, as multiprocessing.spawn decides) or its source cannot be read.
    """
    try:
        prep = multiprocessing.spawn.get_preparation_data("dynsim-sweep")
    except Exception:  # (its preparation is multiprocessing's business; not ours to stop)
        return
    name = prep.get("init_main_from_name")
    path = prep.get("init_main_from_path")
    reruns = (bool(name) and name != "__main__" and not name.endswith(".__main__")) or (
        bool(path) and os.path.splitext(os.path.basename(path))[0] != "ipython")
    main = sys.modules.get("__main__")
    if not reruns or main is None:
        return
    frame = sys._getframe(1)
    while frame is not None and not (frame.f_globals is vars(main)
                                     and frame.f_code.co_name == "<module>"):
        frame = frame.f_back
    if frame is None:
        return
    source = "".join(linecache.getlines(frame.f_code.co_filename))
    if not source or under_main_guard(source, frame.f_lineno) is not False:
        return
    raise ModelError(
        f"sweep: backend={backend!r} runs the members in new processes, which import "
        f"{frame.f_code.co_filename} again; its line {frame.f_lineno} starts the sweep at "
        "the top level, so each of them would start the sweep again. Put the sweep under "
        "the guard:\n\n    if __name__ == \"__main__\":\n        result = ds.sweep(...)\n")


def under_main_guard(source: str, line: int) -> bool | None:
    """Whether ``line`` of a module's ``source`` lies in a branch of an ``if`` whose test
    reads ``__name__`` (``if __name__ == "__main__":``); None if the source does not parse."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return None
    for node in ast.walk(tree):
        if not isinstance(node, ast.If) or not any(
                isinstance(n, ast.Name) and n.id == "__name__" for n in ast.walk(node.test)):
            continue
        for branch in (node.body, node.orelse):
            if branch and branch[0].lineno <= line <= branch[-1].end_lineno:
                return True
    return False


def _is_client(obj) -> bool:
    return type(obj).__name__ == "Client" and hasattr(obj, "submit")


_worker_plan: Plan | None = None


def _init_worker(data: bytes) -> None:
    global _worker_plan
    _worker_plan = pickle.loads(data)


def _worker_chunk(lo: int, hi: int) -> dict:
    return run_chunk(_worker_plan, lo, hi, workers=1)


def _processes(plan: Plan, todo: list, finished) -> None:
    cores = os.cpu_count() or 1
    ctx = multiprocessing.get_context("spawn")  # (a fork would copy this process's threads)
    with ProcessPoolExecutor(cores, mp_context=ctx, initializer=_init_worker,
                             initargs=(pickle.dumps(plan),)) as pool:
        pending = {pool.submit(_worker_chunk, *plan.chunks[k]): k for k in todo}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    k = pending.pop(fut)
                    finished(k, fut.result())
        except BrokenProcessPool as exc:
            for fut in pending:
                fut.cancel()
            raise BrokenProcessPool(
                "sweep: a worker process of backend='processes' ended abruptly (killed, out "
                "of memory, or it failed as it started: a script that calls the sweep outside "
                "'if __name__ == \"__main__\":' does that); the chunks finished before it "
                "are stored if a store was given") from exc
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


def _dask_chunk(plan: Plan, lo: int, hi: int) -> dict:
    return run_chunk(plan, lo, hi, workers=1)


def _dask(plan: Plan, todo: list, finished, backend) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("backend='dask' needs dask.distributed: pip install "
                          "'dynsim[dask]'") from exc
    own = backend == "dask"
    if own:
        cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = backend
    try:
        shared = client.scatter(plan, broadcast=True)
        futures = {client.submit(_dask_chunk, shared, *plan.chunks[k], pure=False,
                                 key=f"dynsim-chunk-{k}-{id(plan)}"): k for k in todo}
        try:
            for fut in as_completed(list(futures)):
                finished(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        if own:
            client.close()
            cluster.close()


# ------------------------------------------------------------------- the result --
def _dataset(xr, plan: Plan, results: dict, contract, fingerprint, computed, reused):
    n = plan.n
    status = np.empty(n, dtype=object)
    message = np.empty(n, dtype=object)
    metric = {name: np.empty(n) for name in plan.metrics}
    saved = {s: np.empty((n, plan.t_eval.size)) for s in plan.save}
    for k, (lo, hi) in enumerate(plan.chunks):
        out = results[k]
        status[lo:hi], message[lo:hi] = out["status"], out["message"]
        for name in plan.metrics:
            metric[name][lo:hi] = out[f"metric:{name}"]
        for s in plan.save:
            saved[s][lo:hi] = out[f"save:{s}"]
    if plan.design == "grid":
        dims = tuple(a.name for a in plan.axes)
        coords = {a.name: a.values for a in plan.axes}
    else:
        dims = ("member",)
        coords = {"member": np.arange(n), **{a.name: ("member", plan.table[a.name])
                                             for a in plan.axes}}

    def shaped(a):
        return a.reshape(plan.shape + a.shape[1:])

    data = {name: (dims, shaped(v)) for name, v in metric.items()}
    data.update({s: (dims + ("time",), shaped(v)) for s, v in saved.items()})
    data["status"] = (dims, shaped(status.astype(str)))
    data["message"] = (dims, shaped(message.astype(str)))
    if plan.save:
        coords["time"] = plan.t_eval
    failed = [b for b in range(n) if message[b]]
    opts = plan.options
    attrs = {"model_hash": model_hash(contract), "dynsim_version": __version__,
             "fingerprint": fingerprint, "design": plan.design,
             "seed": "none" if plan.seed is None else str(plan.seed),
             "t0": plan.t_span[0], "t_end": plan.t_span[1],
             "rtol": float(opts.get("rtol", 1e-6)), "atol": str(opts.get("atol", 1e-9)),
             "method": str(opts.get("method", "auto")), "members": n,
             "failed_members": len(failed), "chunks_computed": computed,
             "chunks_reused": reused}
    result = xr.Dataset(data, coords=coords, attrs=attrs)
    if failed:
        shown = "; ".join(f"member {b} ({_show_values(plan.member_values(b))}): {message[b]}"
                          for b in failed[:5])
        more = f"; and {len(failed) - 5} more (see the status and message variables)" \
            if len(failed) > 5 else ""
        warnings.warn(f"{len(failed)} of {n} sweep members failed; their metrics are NaN: "
                      f"{shown}{more}", SweepWarning, stacklevel=3)
    return result


__all__ = ["sweep", "SweepWarning", "StoreError", "Plan", "run_chunk", "model_hash",
           "under_main_guard"]

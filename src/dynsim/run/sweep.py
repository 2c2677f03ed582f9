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
  digest (a file lost, cut or changed) is computed again, never trusted (see sweep_store).
  With dask installed, the saved trajectories stay in the store once written (or once
  verified when reused): the result holds them as dask arrays read from it when used, so
  a sweep's memory in this process is its metrics and messages, whatever ``save=`` holds
  (a million members of 201 points each is 1.6 GB in the store). Each chunk is checked
  against its digest as it is read: a store removed or overwritten while the result is in
  use raises StoreError, never gives other numbers.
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
import hashlib
import json
import linecache
import multiprocessing
import multiprocessing.spawn
import os
import pickle
import sys
import warnings
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from ..contract.model import contract_of, key_name
from ..core.errors import ModelError, StoreError, SweepWarning
from ..core.progress import check_progress, track
from ..version import __version__
from . import metrics as _metrics
from .simulate import BatchTrajectory, SimulationError, SimulationInterrupted, simulate_batch
from .sweep_plan import Plan, _axes, _check_names, _metrics_of, _table
from .sweep_store import _Store

DESIGNS = ("grid", "zip", "random")
#: A chunk's arrays (states, outputs and inputs at the output times) stay below this.
CHUNK_BYTES = 64 * 2**20
#: and a chunk holds at most this many members (progress and balance across workers)
MAX_CHUNK = 4096
#: the output grid of metrics that need one, when t_eval is not given
GRID_POINTS = 201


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
    _check_arguments(design, n, seed, t_end, options)
    check_progress(progress, "sweep")
    report = progress if callable(progress) else None
    bar = False if quiet or report is not None else progress
    fixed, axes = _axes(contract, params or {}, x0 or {}, design)
    table, shape = _table(axes, design, n, seed)
    metrics, save = _metrics_of(metrics, save)
    _check_names(contract, metrics, save)
    t_span = (0.0, float(t_end)) if np.ndim(t_end) == 0 else tuple(map(float, t_end))
    t_eval = _output_times(t_span, t_eval, metrics, save)
    n_members = int(np.prod(shape))
    plan = Plan(model=model, fixed_params=fixed["params"], fixed_x0=fixed["x0"],
                inputs=dict(inputs or {}), axes=axes, table=table, t_span=t_span,
                t_eval=t_eval, options=dict(options), metrics=metrics, save=save,
                design=design, shape=shape, seed=seed, n=n_members)
    _cut_into_chunks(plan, contract, chunk)
    fingerprint = _fingerprint(contract, plan)
    st = _Store(store, plan, fingerprint) if store is not None else None
    # with a store (and dask), the saved trajectories stay in it: read back when used
    lazy = {} if st is None else {s: st.saved(s, plan) for s in plan.save}
    lazy = {s: a for s, a in lazy.items() if a is not None}
    results: dict[int, dict] = {} if st is None else {
        k: _without(out, lazy) for k, out in _stored_chunks(st, plan).items()}
    reused = len(results)
    if st is not None:
        st.warn_damage()
    todo = [k for k in range(len(plan.chunks)) if k not in results]
    done_members = [sum(hi - lo for k, (lo, hi) in enumerate(plan.chunks) if k in results)]

    def finished(k, out):
        lo, hi = plan.chunks[k]
        if st is not None:
            st.write(k, lo, hi, out)
        results[k] = _without(out, lazy)
        done_members[0] += hi - lo
        if report is not None:
            report(done_members[0], n_members)

    with track("sweep", n_members, lambda: done_members[0], unit="member", show=bar,
               integer=True):
        _execute(plan, todo, finished, backend)
    return _dataset(xr, plan, results, contract, fingerprint, len(todo), reused, lazy)


def _without(out: dict, lazy: dict) -> dict:
    """A chunk's results without the saved trajectories the store keeps (``lazy``)."""
    return {key: v for key, v in out.items()
            if not (key.startswith("save:") and key[len("save:"):] in lazy)}


def _check_arguments(design: str, n, seed, t_end, options: dict) -> None:
    """The design is known, n and seed go with design='random', t_end is given, and the
    workers are the backend's."""
    if design not in DESIGNS:
        raise ModelError(f"sweep: design={design!r}; it is one of {', '.join(DESIGNS)}")
    if design != "random" and (n is not None or seed is not None):
        raise ModelError(f"sweep: n and seed belong to design='random', not {design!r}")
    if t_end is None:
        raise ModelError("sweep: give t_end, the end time (or (t0, t_end))")
    if "workers" in options:
        raise ModelError("sweep: the backend sets the workers; give backend= instead")


def _output_times(t_span: tuple, t_eval, metrics: dict, save: list) -> np.ndarray:
    """The members' output times: t_eval as given; else GRID_POINTS over the span where a
    saved trajectory or a function metric needs a grid, else the span's two ends."""
    # the built-in metrics are read off each member's dense output, and need no grid
    needs_grid = bool(save) or any(not isinstance(m, _metrics.Metric)
                                   for m in metrics.values())
    if t_eval is None:
        t_eval = (np.linspace(t_span[0], t_span[1], GRID_POINTS) if needs_grid
                  else np.array(t_span))
    return np.ascontiguousarray(t_eval, dtype=float)


def _cut_into_chunks(plan: Plan, contract, chunk) -> None:
    """The plan's members per chunk (given, or as many as keep a chunk's arrays below
    CHUNK_BYTES, at most MAX_CHUNK) and its chunks, (lo, hi) each."""
    width = len(contract.states) + len(contract.outputs) + len(contract.inputs)
    per_member = max(1, plan.t_eval.size * width * 8 * 2)  # (the batch's arrays and a copy)
    plan.chunk = int(chunk) if chunk else max(1, min(MAX_CHUNK, CHUNK_BYTES // per_member))
    if plan.chunk < 1:
        raise ModelError(f"sweep: chunk = {chunk!r} must be a positive whole number")
    plan.chunks = [(lo, min(lo + plan.chunk, plan.n))
                   for lo in range(0, plan.n, plan.chunk)]


def _stored_chunks(st: _Store, plan: Plan) -> dict[int, dict]:
    """The chunks the store holds finished and verified, by index."""
    results = {}
    for k, (lo, hi) in enumerate(plan.chunks):
        out = st.read(k, lo, hi)
        if out is not None:
            results[k] = out
    return results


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
def _dataset(xr, plan: Plan, results: dict, contract, fingerprint, computed, reused,
             lazy: dict):
    """The sweep's Dataset; the saved trajectories in ``lazy`` (name -> dask array) are the
    store's, read when used."""
    n = plan.n
    status = np.empty(n, dtype=object)
    message = np.empty(n, dtype=object)
    metric = {name: np.empty(n) for name in plan.metrics}
    saved = {s: lazy[s] if s in lazy else np.empty((n, plan.t_eval.size)) for s in plan.save}
    for k, (lo, hi) in enumerate(plan.chunks):
        out = results[k]
        status[lo:hi], message[lo:hi] = out["status"], out["message"]
        for name in plan.metrics:
            metric[name][lo:hi] = out[f"metric:{name}"]
        for s in plan.save:
            if s not in lazy:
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
    # (Python strings, not fixed-width: one long message among a million members would
    # make every member's as wide, 1.2 GB for a 300-character one)
    data["status"] = (dims, shaped(status))
    data["message"] = (dims, shaped(message))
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

"""A sweep on a Dask cluster of separate processes, started as a user starts them (issue 26
item 6): ``dask scheduler`` and two ``dask worker`` processes over TCP, each worker one
process of one thread. One worker is killed (SIGKILL) while the sweep runs; the sweep
must still return every member exactly once, equal to a local batch of the same members,
and its throughput per worker is compared with the local batch's.

With ``--store``: the members stream to a zarr store through the cluster, and the client's
peak resident memory is printed (the issue asks < 1 GiB for 1,000,000 members).

Run: .venv/bin/python benchmarks/bench_cluster.py [members]   (default 200000)
     .venv/bin/python benchmarks/bench_cluster.py --store [members]   (default 1000000)
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import sympy as sp
from _common import fmt, machine

import dynsim as ds

BIN = Path(sys.executable).parent


def oscillator():
    """x'' + 2 z w x' + w^2 x = 0 from x = 1: the sweep's model (w, z swept)."""
    x, v = sp.symbols("x v", real=True)
    w, z = ds.parameters("w z", positive=True)
    return ds.StateSpace([v, -(w**2) * x - 2 * z * w * v], [x, v]), x, v, w, z


def start(cmd: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


class Cluster:
    """``dask scheduler`` and ``workers`` ``dask worker`` processes (one process of one
    thread each) over TCP, as a user starts them; ``procs[1:]`` are the workers."""

    def __init__(self, workers: int = 2):
        self.tmp = tempfile.TemporaryDirectory()
        tmp = Path(self.tmp.name)
        self.file = tmp / "scheduler.json"
        self.procs = [start([str(BIN / "dask"), "scheduler", "--scheduler-file",
                             str(self.file), "--port", "0", "--dashboard-address", ":0"],
                            tmp / "scheduler.log")]
        for _ in range(200):
            if self.file.exists() and self.file.read_text().strip():
                break
            time.sleep(0.1)
        self.procs += [start([str(BIN / "dask"), "worker", "--scheduler-file", str(self.file),
                              "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                             tmp / f"worker{k}.log") for k in range(workers)]

    def close(self) -> None:
        for p in self.procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in self.procs:
            p.wait(timeout=30)
        self.tmp.cleanup()


def streamed(members: int, points: int = 201) -> None:
    """``members`` members to a zarr store through the cluster, metrics and a saved
    trajectory of ``points`` points each (201: 1.6 GB of trajectories for a million
    members, which stay in the store); the client's peak resident memory."""
    import resource

    from dask.distributed import Client

    ss, x, v, w, z = oscillator()
    cluster = Cluster(2)
    try:
        client = Client(scheduler_file=str(cluster.file), timeout=60)
        client.wait_for_workers(2, timeout=120)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = ds.sweep(ss, params={z: 0.1, w: list(np.linspace(0.5, 5.0, members))},
                           x0={x: 1.0, v: 0.0}, t_end=10.0, quiet=True,
                           metrics={"final_x": ds.metrics.final("x")}, save=["x"],
                           t_eval=np.linspace(0.0, 10.0, points), store=f"{tmp}/sweep.zarr",
                           backend=client, chunk=max(members // 200, 1), rtol=1e-8,
                           atol=1e-10)
            took = time.perf_counter() - t0
            ok = int((res["status"].values == "ok").sum())
            # the saved trajectories read back from the store: the last member's end
            end = float(res["x"][-1, -1])
            assert np.isfinite(end), end
        client.close()
    finally:
        cluster.close()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"# bench_cluster.py --store: {machine()}, {members} members, 2 workers over TCP")
    print("| members | saved points each | time | members/s | ok | client peak resident "
          "memory | target |")
    print("|---|---|---|---|---|---|---|")
    print(f"| {members:,} | {points} ({members * points * 8 / 2**30:.1f} GiB) | {fmt(took)} | "
          f"{members / took:,.0f} | {ok:,} | {rss:,.0f} MiB | < 1 GiB |")


def main(members: int = 20000) -> None:
    from dask.distributed import Client

    ss, x, v, w, z = oscillator()
    ws = np.linspace(0.5, 5.0, members)
    # final(x) is read off each member's end (the batch's own); a metric read off the dense
    # output reruns each member alone, and would time that instead of the cluster
    metrics = {"final_x": ds.metrics.final("x"), "final_v": ds.metrics.final("v")}
    common = dict(params={z: 0.1, w: list(ws)}, x0={x: 1.0, v: 0.0}, t_end=10.0,
                  metrics=metrics, quiet=True, rtol=1e-8, atol=1e-10)
    t0 = time.perf_counter()
    local = ds.sweep(ss, **common)
    t_local = time.perf_counter() - t0
    cluster = Cluster(2)
    workers = cluster.procs[1:]
    try:
        client = Client(scheduler_file=str(cluster.file), timeout=60)
        client.wait_for_workers(2, timeout=120)
        # a warm-up sweep: each worker loads (or compiles) the model once
        ds.sweep(ss, **{**common, "params": {z: 0.1, w: list(ws[:8])}}, backend=client,
                 chunk=4)
        t0 = time.perf_counter()
        clustered = ds.sweep(ss, **common, backend=client, chunk=max(members // 40, 1))
        t_cluster = time.perf_counter() - t0

        # again, with a worker killed once the sweep is under way
        killed = {}

        def kill_one():
            time.sleep(max(0.3 * t_cluster, 0.2))
            os.killpg(workers[0].pid, signal.SIGKILL)
            killed["at"] = time.perf_counter() - t1

        t1 = time.perf_counter()
        killer = threading.Thread(target=kill_one)
        killer.start()
        survived = ds.sweep(ss, **common, backend=client, chunk=max(members // 40, 1))
        t_killed = time.perf_counter() - t1
        killer.join()
        client.close()
    finally:
        cluster.close()
    same = all(np.array_equal(local[m].values, clustered[m].values)
               and np.array_equal(local[m].values, survived[m].values) for m in metrics)
    ok = bool((survived["status"].values == "ok").all())
    print(f"# bench_cluster.py: {machine()}, {members} members, 2 workers over TCP")
    print("| run | time | members/s | per worker / local batch | all members, equal to local |")
    print("|---|---|---|---|---|")
    print(f"| local batch (this process, {os.cpu_count()} threads) | {fmt(t_local)} | "
          f"{members / t_local:,.0f} | - | - |")
    per_worker = members / t_cluster / 2 / (members / t_local / (os.cpu_count() or 1))
    print(f"| dask, 2 worker processes | {fmt(t_cluster)} | {members / t_cluster:,.0f} | "
          f"{per_worker:.2f} | {same} |")
    print(f"| dask, one worker killed at {killed.get('at', float('nan')):.2f} s | "
          f"{fmt(t_killed)} | {members / t_killed:,.0f} | - | {same and ok} |")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--store"]
    if "--store" in sys.argv:
        streamed(int(args[0]) if args else 1_000_000, *(int(a) for a in args[1:2]))
    else:
        main(int(args[0]) if args else 200000)

"""Sweeps (issue 13): simulate_batch beside a numba prange Dormand-Prince, the sweep layer's
cost over simulate_batch, and a 100,000-member sweep in this process and on Dask.

The problem is bench_simulate's batch: the double pendulum (unit masses and lengths), initial
angles q0 in [0.5, 2.5] and q1 = pi/2, at rest, 10 s, RK45, rtol 1e-8, atol 1e-10.

1. 10,000 members, 201 output points: dynsim simulate_batch against benchmarks/ref/numba_dp.py
   (numba prange, SciPy's RK45 step control and dense output; same steps). Anchor (the
   performance review): numba 1.21 s, dynsim 1.98 s.
2. The sweep layer: ds.sweep(design="zip") with final-state metrics against the bare
   simulate_batch of the same members and output times. Target: below 5 % more.
3. 100,000 members, final-state metrics: this process (peak memory of a fresh process,
   target below 1 GiB) and a Dask LocalCluster of 1 and of 2 single-threaded workers (target:
   2 workers at least 1.7x faster than 1).

Run: .venv/bin/python benchmarks/bench_sweep.py [--members N]   (part 3's N, default 100000)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from _common import best_of, fmt, machine

import dynsim as ds
from dynsim.examples import n_link_pendulum

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "ref"))
OPTS = dict(rtol=1e-8, atol=1e-10, method="RK45")


def double_pendulum():
    ex = n_link_pendulum(2)
    ss = ex.model.equations().state_space()
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    return ex, ss, vals


def members(ex, n):
    return {ex.q[0]: np.linspace(0.5, 2.5, n), ex.q[1]: np.pi / 2,
            "q0_dot": 0.0, "q1_dot": 0.0}


def final_metrics():
    return [ds.metrics.final(n) for n in ("q0", "q1", "q0_dot", "q1_dot")]


def part1(ex, ss, vals, n=10_000):
    print(f"\n1. {n:,} double pendulums, 10 s, 201 output points, RK45 rtol 1e-8, "
          f"{os.cpu_count()} threads")
    import numba_dp
    numba_dp.integrate(np.array([0.5, 1.0]))  # compile (numba's cache)
    q0 = np.linspace(0.5, 2.5, n)
    t_nb, (out_nb, steps_nb) = best_of(lambda: numba_dp.integrate(q0), repeat=3)
    x0 = members(ex, n)
    ss.simulate_batch(10, x0=x0, params=vals, **OPTS)
    t_ds, res = best_of(lambda: ss.simulate_batch(10, x0=x0, params=vals, **OPTS), repeat=3)
    diff = np.abs(res.states[:, -1, :] - out_nb[:, -1, :])
    print(f"{'path':<44} | {'wall':>8} | {'steps':>11} | vs numba")
    print("-" * 80)
    print(f"{'numba prange Dormand-Prince (anchor)':<44} | {fmt(t_nb):>8} | "
          f"{int(steps_nb.sum()):>11,} | 1.00x")
    print(f"{'dynsim simulate_batch':<44} | {fmt(t_ds):>8} | "
          f"{int(res.stats['steps'].sum()):>11,} | {t_ds / t_nb:.2f}x")
    print(f"final states: median |difference| {np.median(diff):.1e}, largest {diff.max():.1e} "
          "(the largest in chaotic members)")
    print("anchor (review): numba 1.21 s, dynsim 1.98 s (1.64x); target: no slower than numba")


def part2(ex, ss, vals, n=10_000):
    print(f"\n2. the sweep layer over simulate_batch: {n:,} members, final states")
    x0 = members(ex, n)
    q0 = x0.pop(ex.q[0])
    bare = dict(x0={**x0, ex.q[0]: q0}, params=vals, t_eval=[0.0, 10.0], **OPTS)
    ss.simulate_batch(10, **bare)
    kw = dict(params=vals, x0={**x0, ex.q[0]: q0}, t_end=10.0, metrics=final_metrics(),
              design="zip", quiet=True, **OPTS)
    ds.sweep(ss, **kw)
    t_b, _ = best_of(lambda: ss.simulate_batch(10, **bare), repeat=5)
    t_s, _ = best_of(lambda: ds.sweep(ss, **kw), repeat=5)
    print(f"simulate_batch {fmt(t_b)}, ds.sweep {fmt(t_s)}: {100 * (t_s / t_b - 1):+.1f} % "
          f"({1e6 * (t_s - t_b) / n:.2f} us per member; target below +5 %)")


CHILD = """
import resource, sys, time
sys.path.insert(0, {here!r})
from bench_sweep import double_pendulum, members, final_metrics, OPTS
import dynsim as ds
ex, ss, vals = double_pendulum()
x0 = members(ex, {n})
t = time.perf_counter()
res = ds.sweep(ss, params=vals, x0=x0, t_end=10.0, metrics=final_metrics(), design="zip",
               quiet=True, backend={backend}, **OPTS)
wall = time.perf_counter() - t
assert res.attrs["failed_members"] == 0
print(wall, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def child(n, backend="None"):
    code = CHILD.format(here=str(HERE), n=n, backend=backend)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    wall, rss = out.stdout.split()[-2:]
    return float(wall), float(rss)


def part3(ex, ss, vals, n):
    print(f"\n3. {n:,} members, 10 s, final-state metrics")
    wall, rss = child(n)
    print(f"this process (threads): {fmt(wall)}, peak RSS of the whole process {rss:.0f} MiB "
          "(target below 1024 MiB)")
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("dask.distributed is not installed: pip install 'dynsim[dask]'")
        return
    times = {}
    for workers in (1, 2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        try:
            kw = dict(params=vals, x0=members(ex, n), t_end=10.0, metrics=final_metrics(),
                      design="zip", quiet=True, backend=client, **OPTS)
            ds.sweep(ss, **{**kw, "x0": members(ex, 64)})  # the workers load the model
            t0 = time.perf_counter()
            res = ds.sweep(ss, **kw)
            times[workers] = time.perf_counter() - t0
            mem = client.run(lambda: __import__("psutil").Process().memory_info().rss)
        finally:
            client.close()
            cluster.close()
        print(f"Dask LocalCluster, {workers} worker(s): {fmt(times[workers])}, "
              f"{res.attrs['chunks_computed']} chunks, worker RSS "
              f"{max(mem.values()) / 2**20:.0f} MiB")
    print(f"2 workers against 1: {times[1] / times[2]:.2f}x (target at least 1.7x)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=100_000)
    args = ap.parse_args()
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    ex, ss, vals = double_pendulum()
    part1(ex, ss, vals)
    part2(ex, ss, vals)
    part3(ex, ss, vals, args.members)


if __name__ == "__main__":
    main()

"""run/sweep.py on a Dask cluster of separate processes (issue 26 item 6): ``dask
scheduler`` and two ``dask worker`` processes over TCP, started as a user starts them. A
worker killed (SIGKILL) once the first chunk is in loses nothing and duplicates nothing:
every member comes back once, equal to the same sweep run in this process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

distributed = pytest.importorskip("dask.distributed")
DASK = Path(sys.executable).parent / "dask"


def _start(args, log):
    return subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded worker processes; the workers' Popen objects."""
    if not DASK.exists():
        pytest.skip("the dask command is not installed beside this Python")
    file = tmp_path / "scheduler.json"
    log = (tmp_path / "cluster.log").open("w")
    procs = [_start(["scheduler", "--scheduler-file", str(file), "--port", "0",
                     "--dashboard-address", ":0"], log)]
    deadline = time.monotonic() + 60
    while not (file.exists() and file.read_text().strip()):
        if time.monotonic() > deadline:
            pytest.fail("the dask scheduler did not start within 60 s")
        time.sleep(0.1)
    procs += [_start(["worker", "--scheduler-file", str(file), "--nworkers", "1",
                      "--nthreads", "1", "--no-dashboard"], log) for _ in range(2)]
    client = distributed.Client(scheduler_file=str(file), timeout=60)
    try:
        client.wait_for_workers(2, timeout=120)
        yield client, procs[1:]
    finally:
        client.close()
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            p.wait(timeout=30)
        log.close()


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_member(cluster):
    """A damped oscillator over 400 values of w, in 40 chunks: worker 0 is killed when
    the first chunk is in. Its chunks run again on the other worker; every member's final
    x is the local sweep's, bit for bit, and every status is ok."""
    client, workers = cluster
    x, v = sp.symbols("x v", real=True)
    w, z = ds.parameters("w z", positive=True)
    ss = ds.StateSpace([v, -(w**2) * x - 2 * z * w * v], [x, v])
    common = dict(params={z: 0.1, w: list(np.linspace(0.5, 5.0, 400))}, x0={x: 1.0, v: 0.0},
                  t_end=10.0, metrics={"final_x": ds.metrics.final("x")}, rtol=1e-8,
                  atol=1e-10, chunk=10)
    local = ds.sweep(ss, quiet=True, **common)
    killed = []

    def kill_on_first(done, total):
        if not killed:
            os.killpg(workers[0].pid, signal.SIGKILL)
            killed.append(done)

    res = ds.sweep(ss, backend=client, progress=kill_on_first, **common)
    assert killed and killed[0] < 400  # (killed while chunks were still to come)
    assert workers[0].wait(timeout=30) == -signal.SIGKILL
    assert np.array_equal(res["final_x"].values, local["final_x"].values)
    assert (res["status"].values == "ok").all() and res.attrs["members"] == 400

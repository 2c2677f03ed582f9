"""Sweeps and Monte Carlo (dynsim/sweep.py): each member of a grid, zip or random design is
the run simulate_batch gives for its values; results are labelled by the swept names;
failures are named; a store resumes an interrupted sweep with nothing recomputed; a Dask
worker killed mid-sweep loses nothing."""

from __future__ import annotations

import os
import signal
import warnings

import numpy as np
import pytest
import sympy as sp
from scipy import stats

import dynsim as ds
from dynsim import examples
from dynsim.core.errors import ModelError

xr = pytest.importorskip("xarray")
M = ds.metrics


@pytest.fixture(scope="module")
def pend():
    ex = examples.pendulum()
    return ex, ex.model.equations().state_space()


def fixed(ex):
    """m and g, with c and l to be given after them (the swept names' order is the dict's)"""
    return {ex.m: 1.0, ex.g: 9.81}


def base(ex, **over):
    kw = dict(x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0}, t_end=3.0,
              rtol=1e-9)
    kw.update(over)
    return kw


def test_a_grid_is_labelled_by_the_swept_names_and_each_member_is_its_own_run(pend):
    """dims (c, l) with the values as coordinates; member (i, j) is simulate_batch's run
    with c[i], l[j], to the last bit."""
    ex, ss = pend
    cs, ls = np.array([0.1, 0.3, 0.7]), np.array([0.4, 0.5, 0.8, 1.2])
    res = ds.sweep(ss, params={**fixed(ex), ex.c: cs, ex.l: ls},
                   metrics=[M.final("theta"), M.peak("theta_dot")], **base(ex))
    assert res.final_theta.dims == ("c", "l") and res.final_theta.shape == (3, 4)
    np.testing.assert_array_equal(res.c.values, cs)
    np.testing.assert_array_equal(res.l.values, ls)
    C, L = np.meshgrid(cs, ls, indexing="ij")
    direct = ss.simulate_batch(3.0, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                               params={**ex.values, ex.c: C.ravel(), ex.l: L.ravel()},
                               rtol=1e-9, t_eval=[0.0, 3.0])
    np.testing.assert_array_equal(res.final_theta.values.ravel(), direct["theta"][:, -1])
    assert res.attrs["members"] == 12 and res.attrs["failed_members"] == 0
    assert res.attrs["model_hash"] and res.attrs["dynsim_version"] == ds.__version__
    assert res.attrs["rtol"] == 1e-9
    assert set(res.to_dataframe().index.names) == {"c", "l"}


def test_zip_pairs_the_lists_and_random_draws_reproducibly_from_scipy_stats(pend):
    ex, ss = pend
    z = ds.sweep(ss, params={**fixed(ex), ex.c: [0.1, 0.2], ex.l: [0.5, 1.0]}, design="zip",
                 metrics={"end": M.final("theta")}, **base(ex))
    assert z.end.dims == ("member",)
    np.testing.assert_array_equal(z.l.values, [0.5, 1.0])
    r1 = ds.sweep(ss, params={**fixed(ex), ex.c: stats.uniform(0.1, 0.4),
                              ex.l: ("norm", 0.5, 0.01)}, design="random", n=30, seed=7,
                  metrics={"end": M.final("theta")}, **base(ex))
    rng = np.random.default_rng(7)  # the draws are scipy's, in the order given
    np.testing.assert_array_equal(r1.c.values, stats.uniform(0.1, 0.4).rvs(30, random_state=rng))
    np.testing.assert_array_equal(r1.l.values, stats.norm(0.5, 0.01).rvs(30, random_state=rng))
    r2 = ds.sweep(ss, params={**fixed(ex), ex.c: stats.uniform(0.1, 0.4),
                              ex.l: ("norm", 0.5, 0.01)}, design="random", n=30, seed=7,
                  metrics={"end": M.final("theta")}, **base(ex))
    np.testing.assert_array_equal(r1.end.values, r2.end.values)
    assert len(r1.to_pandas()) == 30


def test_function_metrics_and_saved_trajectories_agree_with_the_built_in_ones(pend):
    """A function metric gets each member's run; the built-in peak, read off the dense
    output, is at least the largest saved sample, and the rms is the member's own to 1e-9
    (Simpson's rule on a fine t_eval of that member's run)."""
    from scipy.integrate import simpson
    ex, ss = pend
    cs = [0.1, 0.5, 1.0]
    res = ds.sweep(ss, params={**ex.values, ex.c: cs},
                   metrics={"peak": M.peak("theta"), "mine": lambda tr: np.abs(tr["theta"]).max(),
                            "rms": M.rms("theta")},
                   save=["theta"], **base(ex))
    assert np.all(res.peak.values >= res.mine.values)
    np.testing.assert_allclose(res.mine.values, np.abs(res.theta.values).max(axis=1),
                               rtol=1e-15)
    assert res.theta.dims == ("c", "time") and res.time.size == 201
    for i, c in enumerate(cs):
        kw = base(ex)
        t = np.linspace(0, 3.0, 20001)
        th = ss.simulate(3.0, x0=kw["x0"], inputs=kw["inputs"], params={**ex.values, ex.c: c},
                         rtol=1e-9, t_eval=t)["theta"]
        assert res.rms.values[i] == pytest.approx(np.sqrt(simpson(th**2, x=t) / 3.0), rel=1e-9)


def test_failed_members_are_named_with_their_values_never_silently_nan():
    """x' = a x overflows for a = 300 within 10 s: that member's metric is NaN, its status
    and message say why, and the warning names its index and value."""
    x = sp.Symbol("x")
    a = ds.parameters("a", real=True)
    model = ds.StateSpace([a * x], [x])
    with pytest.warns(ds.SweepWarning, match=r"1 of 3 sweep members failed.*member 2 \(a = 300\)"):
        res = ds.sweep(model, params={a: [-1.0, 0.5, 300.0]}, x0={x: 1.0}, t_end=10.0,
                       metrics=[M.final("x")])
    assert np.isfinite(res.final_x.values[:2]).all() and np.isnan(res.final_x.values[2])
    assert res.status.values[2] != "ok" and res.message.values[2]
    assert list(res.status.values[:2]) == ["ok", "ok"]
    assert res.attrs["failed_members"] == 1
    # the messages are Python strings, one pointer a member: the failed member's long
    # message does not widen every member's (a fixed-width array would be 4 bytes a
    # character a member: 1.2 GB for a million members and one 300-character message)
    assert res.message.dtype == object and res.message.values.nbytes == 8 * 3
    assert len(res.message.values[2]) > 40 and res.message.values[0] == ""


def test_bad_input_is_named(pend):
    ex, ss = pend
    kw = base(ex)
    with pytest.raises(ModelError, match=r"params gives 'mass', which is not a parameter.*"):
        ds.sweep(ss, params={**ex.values, "mass": [1, 2]}, metrics=[M.final("theta")], **kw)
    with pytest.raises(ModelError, match="'zip' takes lists of one length; c has 2, l has 3"):
        ds.sweep(ss, params={**fixed(ex), ex.c: [1, 2], ex.l: [1, 2, 3]}, design="zip",
                 metrics=[M.final("theta")], **kw)
    with pytest.raises(ModelError, match=r"'normal', which is not a scipy.stats distribution"
                                         r" \(did you mean norm"):
        ds.sweep(ss, params={**ex.values, ex.c: ("normal", 1, 0.1)}, design="random", n=5,
                 metrics=[M.final("theta")], **kw)
    with pytest.raises(ModelError, match="needs n"):
        ds.sweep(ss, params={**ex.values, ex.c: ("norm", 1, 0.1)}, design="random",
                 metrics=[M.final("theta")], **kw)
    with pytest.raises(ModelError, match="metric final_thetaa reads 'thetaa'.*did you mean theta"):
        ds.sweep(ss, params={**ex.values, ex.c: [1, 2]}, metrics=[M.final("thetaa")], **kw)

    def broken(tr):
        return 1 / 0

    with pytest.raises(ModelError, match=r"the metric broken failed on member 0 \(c = 1\): "
                                         "ZeroDivisionError"):
        ds.sweep(ss, params={**ex.values, ex.c: [1, 2]}, metrics={"broken": broken}, **kw)
    with pytest.raises(ModelError, match="backend="):
        ds.sweep(ss, params={**ex.values, ex.c: [1, 2]}, metrics=[M.final("theta")],
                 backend="gpu", **kw)
    with pytest.raises(ModelError, match="nothing is swept"):
        ds.sweep(ss, params=ex.values, metrics=[M.final("theta")], **kw)


def test_an_interrupted_sweep_resumes_from_its_store_with_nothing_recomputed(pend, tmp_path):
    """A KeyboardInterrupt from the progress callback after 3 of 8 chunks leaves those in
    the store; the rerun computes only the other 5 and equals an uninterrupted sweep."""
    ex, ss = pend
    kw = dict(params={**fixed(ex), ex.c: np.linspace(0.1, 1, 8),
                      ex.l: np.linspace(0.3, 1, 5)},
              metrics=[M.final("theta"), M.peak("theta")], chunk=5, **base(ex))
    whole = ds.sweep(ss, **kw)
    seen = []

    def stop(done, total):
        seen.append(done)
        if len(seen) == 3:
            raise KeyboardInterrupt

    store = tmp_path / "sweep.zarr"
    with pytest.raises(KeyboardInterrupt):
        ds.sweep(ss, store=store, progress=stop, **kw)
    assert seen == [5, 10, 15]
    again = ds.sweep(ss, store=store, **kw)
    assert again.attrs["chunks_reused"] == 3 and again.attrs["chunks_computed"] == 5
    for v in ("final_theta", "peak_theta"):
        np.testing.assert_array_equal(again[v].values, whole[v].values)
    done = ds.sweep(ss, store=store, **kw)
    assert done.attrs["chunks_computed"] == 0
    with pytest.raises(ModelError, match="holds another sweep"):
        ds.sweep(ss, store=store, **{**kw, "rtol": 1e-6})


@pytest.mark.slow
def test_the_processes_backend_gives_the_serial_result(pend):
    ex, ss = pend
    kw = dict(params={**ex.values, ex.c: np.linspace(0.1, 1, 6)},
              metrics=[M.final("theta")], chunk=2, **base(ex))
    np.testing.assert_array_equal(ds.sweep(ss, backend="processes", **kw).final_theta.values,
                                  ds.sweep(ss, **kw).final_theta.values)


def test_quiet_turns_the_progress_bar_off(pend, capsys, monkeypatch):
    from dynsim.core import progress
    monkeypatch.setattr(progress, "DELAY", 0.0)
    ex, ss = pend
    kw = dict(params={**ex.values, ex.c: [0.1, 0.2]}, metrics=[M.final("theta")], **base(ex))
    ds.sweep(ss, quiet=True, **kw)
    assert "sweep" not in capsys.readouterr().err
    ds.sweep(ss, **kw)
    assert "sweep" in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_dask_worker_loses_nothing(pend):
    """LocalCluster of 2 workers; one is killed (SIGKILL) when the first chunk arrives; the
    scheduler reruns its chunks elsewhere and the result equals the serial sweep."""
    distributed = pytest.importorskip("dask.distributed")
    ex, ss = pend
    kw = dict(params={**fixed(ex), ex.c: np.linspace(0.1, 1, 12),
                      ex.l: np.linspace(0.3, 1, 4)},
              metrics=[M.final("theta")], chunk=3, **base(ex, t_end=400.0))
    serial = ds.sweep(ss, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
        client = distributed.Client(cluster)
    try:
        pids = list(client.run(os.getpid).values())
        killed = []

        def kill_one(done, total):
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        res = ds.sweep(ss, backend=client, progress=kill_one, **kw)
    finally:
        client.close()
        cluster.close()
    assert killed
    np.testing.assert_array_equal(res.final_theta.values, serial.final_theta.values)
    assert res.attrs["failed_members"] == 0


def test_initial_states_are_swept_like_parameters(pend):
    """A grid over the initial angle: member i is the run from theta0[i]."""
    ex, ss = pend
    th0 = np.array([0.2, 1.0, 2.5])
    res = ds.sweep(ss, params=ex.values, x0={ex.theta: th0, "theta_dot": 0.0},
                   inputs={ex.tau: 0}, t_end=2.0, metrics=[M.final("theta_dot")], rtol=1e-9)
    assert res.final_theta_dot.dims == ("theta",)
    direct = ss.simulate_batch(2.0, x0={ex.theta: th0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                               params=ex.values, rtol=1e-9, t_eval=[0.0, 2.0])
    np.testing.assert_array_equal(res.final_theta_dot.values, direct["theta_dot"][:, -1])


def test_ctrl_c_inside_a_chunk_stores_only_the_chunks_that_finished(pend, tmp_path,
                                                                   monkeypatch):
    """Ctrl-C during chunk 2 (simulate_batch raises SimulationInterrupted with the members
    as far as they got): the sweep stops, chunk 1 alone is stored as done, and the rerun
    computes the rest."""
    import sys

    from dynsim.run.simulate import SimulationInterrupted
    sweep_module = sys.modules["dynsim.run.sweep"]  # (ds.sweep is the function)
    ex, ss = pend
    real = sweep_module.simulate_batch
    calls = []

    def interrupted_second(*args, **kw):
        calls.append(1)
        res = real(*args, **kw)
        if len(calls) == 2:
            raise SimulationInterrupted("the batch was interrupted (Ctrl-C)", res)
        return res

    kw = dict(params={**fixed(ex), ex.c: [0.1, 0.2, 0.3, 0.4], ex.l: 0.5},
              metrics=[M.final("theta")], chunk=2, **base(ex))
    store = tmp_path / "s.zarr"
    monkeypatch.setattr(sweep_module, "simulate_batch", interrupted_second)
    with pytest.raises(KeyboardInterrupt):
        ds.sweep(ss, store=store, **kw)
    monkeypatch.setattr(sweep_module, "simulate_batch", real)
    again = ds.sweep(ss, store=store, **kw)
    assert again.attrs["chunks_reused"] == 1 and again.attrs["chunks_computed"] == 1
    assert list(again.status.values) == ["ok"] * 4


UNGUARDED = '''
import sympy as sp
import dynsim as ds
x = sp.Symbol("x", real=True)
a = ds.parameters("a")
ss = ds.StateSpace([-a * x], [x])


def study(backend):
    return ds.sweep(ss, params={a: [1.0, 2.0]}, x0={x: 1.0}, t_end=1.0,
                    metrics=[ds.metrics.final("x")], backend=backend, progress=False)


for backend in ("processes", "dask"):
    try:
        study(backend)
    except ds.ModelError as exc:
        print("REFUSED", backend, exc)
'''


@pytest.mark.slow
def test_a_process_sweep_at_a_scripts_top_level_is_refused_before_any_worker_starts(tmp_path):
    """SW19, SW20: spawned workers import the script again; unguarded, each would start the
    sweep again (BrokenProcessPool, "Nanny failed to start"). The sweep is refused at once,
    naming the script's line and showing the __main__ guard, for both backends."""
    import subprocess
    import sys
    script = tmp_path / "study.py"
    script.write_text(UNGUARDED)
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    refused = [line for line in run.stdout.splitlines() if line.startswith("REFUSED")]
    assert [r.split()[1] for r in refused] == ["processes", "dask"]
    line = UNGUARDED.splitlines().index("        study(backend)") + 1
    assert f"import {script} again; its line {line} starts the sweep" in run.stdout
    assert 'if __name__ == "__main__":' in run.stdout
    assert "BrokenProcessPool" not in run.stderr and "Nanny" not in run.stderr


def test_the_guard_is_found_where_python_would_skip_the_block():
    """under_main_guard: a line in either branch of an if testing __name__ is guarded; one
    at the top level, in a function body or under another if is not."""
    from dynsim.run.sweep import under_main_guard
    src = ("import dynsim\n"                             # 1
           "def main():\n"                               # 2
           "    dynsim.run.sweep()\n"                        # 3
           "main()\n"                                    # 4
           "if __name__ == '__main__':\n"                # 5
           "    x = 1\n"                                 # 6
           "    main()\n"                                # 7
           "else:\n"                                     # 8
           "    pass\n"                                  # 9
           "if True:\n"                                  # 10
           "    main()\n"                                # 11
           "if '__main__' == __name__ and x:\n"          # 12
           "    main()\n")                               # 13
    assert [under_main_guard(src, n) for n in (3, 4, 6, 7, 9, 11, 13)] == [
        False, False, True, True, True, False, True]
    assert under_main_guard("def (:\n", 1) is None

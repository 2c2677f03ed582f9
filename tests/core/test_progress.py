"""Progress of long stages (dynsim/progress.py): a stage over SLOW seconds is reported at
INFO, and a compilation is announced before it starts with its size and an estimate,
as a warning when the estimate is long (a large model compiling, not hung)."""

from __future__ import annotations

import logging

import numpy as np

from dynsim import examples
from dynsim.core import progress


def test_slow_stages_and_the_compile_are_reported(monkeypatch, caplog, tmp_path):
    monkeypatch.setenv("DYNSIM_CACHE", str(tmp_path))  # a fresh cache: a real compile
    monkeypatch.setattr(progress, "SLOW", 0.0)
    ex = examples.mass_chain(3)
    with caplog.at_level(logging.INFO, logger="dynsim"):
        ss = ex.net.state_space()
        res = ss.simulate(0.1, x0={x: 0.0 for x in ss.state_names}, params=ex.values,
                          inputs={ex.F: 1.0}, t_eval=np.linspace(0, 0.1, 3))
    assert res.status == "ok"
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert "derivation of the equations of 3 coordinates" in text
    assert "state space of 3 coordinates" in text
    assert "C generation for 6 states" in text
    assert "compiling a model of 6 states" in text and "about" in text
    assert all(r.levelno == logging.INFO for r in caplog.records)


def test_a_long_compile_is_announced_as_a_warning(monkeypatch, caplog, tmp_path):
    monkeypatch.setenv("DYNSIM_CACHE", str(tmp_path))
    monkeypatch.setattr(progress, "LONG_COMPILE", 0.0)
    # (a library this process loaded before is used from memory, with no compile to
    # announce: another test on this worker may have run the same chain)
    from dynsim.numeric import build
    monkeypatch.setattr(build, "_loaded", {})
    ex = examples.mass_chain(2)
    ss = ex.net.state_space()
    with caplog.at_level(logging.WARNING, logger="dynsim"):
        ss.simulate(0.1, x0={x: 0.0 for x in ss.state_names}, params=ex.values,
                    inputs={ex.F: 1.0})
    warned = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 1 and "compiling a model of 4 states" in warned[0].getMessage()


def test_the_estimate_grows_with_the_generated_code_not_the_runner():
    small = progress.compile_estimate({"model": 105_000, "jacobian": 5_000})
    large = progress.compile_estimate({"model": 200_000, "equations": 600_000,
                                       "jacobian": 0})
    assert progress.RUNNER_SECONDS <= small < 1.0
    assert large > 5.0  # 600 kB of equations: seconds, announced


# ---------------------------------------------------------------- the progress bar --
def _pendulum():
    ex = examples.pendulum()
    return ex, ex.model.equations().state_space()


def test_a_run_with_a_bar_is_the_same_run_and_the_bar_reaches_the_end_time(capsys):
    """The bar only reads how far the C loop got (t_now): the steps and the motion are the
    ones of a run without it, and the bar ends at t_end in simulated seconds."""
    ex, ss = _pendulum()
    kw = dict(x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                      params=ex.values, rtol=1e-10)
    quiet = ss.simulate(40.0, progress=False, **kw)
    assert capsys.readouterr().err == ""
    shown = ss.simulate(40.0, progress=True, **kw)
    err = capsys.readouterr().err
    assert "simulate" in err and "40/40 s" in err
    assert shown.stats["steps"] == quiet.stats["steps"]
    np.testing.assert_array_equal(shown.t, quiet.t)
    np.testing.assert_array_equal(shown.states, quiet.states)


def test_a_failed_run_stops_its_bar_where_it_failed_and_keeps_its_result(capsys):
    """A run that runs out of steps keeps the trajectory so far; its bar stops short.

    Undamped (c = 0), the pendulum swings for all 1000 s: every method needs thousands of
    steps at rtol = 1e-10. (Damped, it comes to rest, and the automatic choice of Radau
    reaches t = 1000 s in a few hundred large steps.)"""
    import dynsim as ds
    ex, ss = _pendulum()
    try:
        ss.simulate(1000.0, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                    params={**ex.values, ex.c: 0.0},
                    rtol=1e-10, max_steps=500, progress=True)
    except ds.SimulationError as exc:
        reached = exc.result.t[-1]
    else:
        raise AssertionError("500 steps cannot reach t = 1000 s")
    err = capsys.readouterr().err
    assert 0 < reached < 1000 and "/1000 s" in err and "1000/1000 s" not in err


def test_a_batch_bar_counts_the_members():
    ex, ss = _pendulum()
    import io
    import sys
    old, sys.stderr = sys.stderr, io.StringIO()
    try:
        res = ss.simulate_batch(5.0, x0={ex.theta: np.linspace(0.1, 1.0, 50),
                                                "theta_dot": 0}, inputs={ex.tau: 0},
                                params=ex.values, progress=True)
        err = sys.stderr.getvalue()
    finally:
        sys.stderr = old
    assert res.states.shape[0] == 50 and "50/50" in err and "member" in err


def test_a_short_run_draws_no_bar_by_default(capsys):
    ex, ss = _pendulum()
    ss.simulate(1.0, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0}, params=ex.values)
    assert "simulate" not in capsys.readouterr().err


def test_without_tqdm_there_is_no_bar_and_the_run_is_unchanged(monkeypatch, capsys):
    import sys
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # import fails
    ex, ss = _pendulum()
    res = ss.simulate(2.0, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                      params=ex.values,
                      progress=True)
    assert res.status == "ok" and capsys.readouterr().err == ""


def test_a_failing_poll_never_stops_the_computation(capsys):
    """A display error (here the poll raises) must not reach the run it displays."""
    def poll():
        raise RuntimeError("display broke")

    with progress.track("work", 10, poll, show=True) as tr:
        assert tr is not None
    assert "work" in capsys.readouterr().err
    with progress.track("nothing", 10, poll, show=False) as tr:
        assert tr is None


# ------------------------------------------- one progress= for simulate, batch and sweep --
def _three_runs(ex, ss):
    """simulate, simulate_batch and sweep of the pendulum, each taking progress=."""
    import dynsim as ds
    kw = dict(inputs={ex.tau: 0}, params=ex.values)
    x0 = {ex.theta: 1.0, "theta_dot": 0.0}
    return {
        "simulate": (lambda progress: ss.simulate(5.0, x0=x0, progress=progress, **kw), 5.0),
        "simulate_batch": (lambda progress: ss.simulate_batch(
            5.0, x0={ex.theta: np.linspace(0.1, 1.0, 6), "theta_dot": 0.0},
            progress=progress, **kw), 6),
        "sweep": (lambda progress: ds.sweep(
            ss, params={**ex.values, ex.c: [0.1, 0.2, 0.3, 0.4]}, x0=x0,
            inputs={ex.tau: 0}, t_end=5.0, metrics=[ds.metrics.final("theta")], chunk=2,
            progress=progress), 4),
    }


def test_progress_means_the_same_in_simulate_simulate_batch_and_sweep(capsys):
    """False: no bar; True: a bar at once (its total the span or the members); a function:
    no bar, and it is told (done, total), ending at done = total."""
    ex, ss = _pendulum()
    for name, (run, total) in _three_runs(ex, ss).items():
        run(False)
        assert capsys.readouterr().err == "", name
        run(True)
        err = capsys.readouterr().err
        assert name in err and (f"{total:g}/{total:g}" in err), (name, err)
        told: list = []
        run(lambda done, of, told=told: told.append((done, of)))
        assert capsys.readouterr().err == "", name
        assert told and told[-1] == (total, total), (name, told)
        assert all(of == total for _, of in told)
        assert [d for d, _ in told] == sorted(d for d, _ in told), name  # never backwards


def test_progress_of_another_kind_is_refused_by_name():
    import pytest

    from dynsim.core.errors import ModelError
    ex, ss = _pendulum()
    for run, _ in _three_runs(ex, ss).values():
        with pytest.raises(ModelError, match=r"progress='yes'; it is None .* True .* False "
                                             r".* or a function f\(done, total\)"):
            run("yes")


def test_a_failing_progress_function_is_dropped_and_the_run_goes_on(caplog):
    """A progress function of simulate that raises is a display that broke: the run ends
    with its result, and the log says the function is not called again."""
    ex, ss = _pendulum()
    calls = []

    def broken(done, total):
        calls.append(done)
        raise ValueError("plot window closed")

    with caplog.at_level(logging.WARNING, logger="dynsim"):
        res = ss.simulate(5.0, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                          params=ex.values, progress=broken)
    assert res.status == "ok" and len(calls) == 1
    assert "the progress function failed (ValueError: plot window closed)" in caplog.text

"""Progress of long stages (dynsim/progress.py): a stage over SLOW seconds is reported at
INFO, and a compilation is announced before it starts with its size and an estimate,
as a warning when the estimate is long (a large model compiling, not hung)."""

from __future__ import annotations

import logging

import numpy as np

from dynsim import examples, progress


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

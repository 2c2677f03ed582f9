"""Catalogue rows of the simulation front end: simulate(), simulate_batch(), signals and
events (cases A53-A95, B01-B31, D01-D09, E01-E04, G04, G05 of the reliability review).

Each model is built once per session (functools.cache), so that its compiled code is too.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.signals import TooManyEdges
from dynsim.examples import pendulum
from tests.bad_inputs import Case

t = ds.t
OSC_P = {"m": 1.0, "k": 4.0, "c": 0.0}
PEND_P = {"m": 1.0, "l": 0.5, "g": 9.81, "c": 0.2}


@functools.cache
def _ball_model():
    e = ds.parameters("e")
    net = ds.Network("ball")
    net.add(ds.Mass(1.0, "h", gravity=-9.81), ds.Stop("h", lower=0, restitution=e,
                                                      name="floor"))
    return net.state_space(), e


def _ball(x0_h=1.0, e=0.5, t_end=2.0):
    ss, sym = _ball_model()
    return ss.simulate(t_end, x0={"h": x0_h, "h_dot": 0.0}, params={sym: e})


def _h8s5():
    x = ds.coordinates("x")
    m, k, Fc, Fs = ds.parameters("m k Fc Fs")
    law = ds.friction(x.diff(t), Fc, Fs=Fs)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - law)], [x]).equations().state_space()
    return ss.simulate(1, x0={x: 1, "x_dot": 0}, params={m: 1, k: 1, Fc: 0.5, Fs: 0.2})


@functools.cache
def osc():
    """m x'' + c x' + k x = F."""
    x = ds.coordinates("x")
    m, k, c = ds.parameters("m k c")
    F = ds.inputs("F")
    L = ds.Lagrangian(T=m * x.diff(t) ** 2 / 2, V=k * x**2 / 2, D=c * x.diff(t) ** 2 / 2,
                      forces={x: F})
    return L.equations().state_space(), x, F


@functools.cache
def pend():
    """The damped pendulum of dynsim.examples: (state space, theta, tau)."""
    ex = pendulum()
    return ex.model.equations().state_space(), ex.theta, ex.tau


@functools.cache
def decay():
    """x' = -a x."""
    x = sp.Symbol("x", real=True)
    a = ds.parameters("a")
    return ds.StateSpace([-a * x], [x]), x, a


@functools.cache
def fall():
    """h'' = -g (a ball)."""
    h = ds.coordinates("h")
    g = ds.parameters("g")
    return ds.Lagrangian(h.diff(t) ** 2 / 2, g * h).equations().state_space(), h


def dec(t_span=1.0, **kw):
    ss, x, a = decay()
    kw.setdefault("x0", {x: 1.0})
    return ss.simulate(t_span, params={a: 1.0}, **kw)


def oscs(t_span=1.0, x0=None, params=None, **kw):
    ss, x, F = osc()
    kw.setdefault("inputs", {F: 0})
    return ss.simulate(t_span, x0=x0 or {x: 1.0, "x_dot": 0.0}, params=params or OSC_P, **kw)


def oscb(t_span=1.0, **kw):
    ss, x, F = osc()
    kw.setdefault("inputs", {F: 0})
    return ss.simulate_batch(t_span, x0={x: np.array([1.0, 2.0]), "x_dot": 0.0},
                             params={"m": 1, "k": 1.0, "c": 0}, **kw)


def pends(**kw):
    ss, th, tau = pend()
    kw.setdefault("x0", {th: 1.0, "theta_dot": 0.0})
    kw.setdefault("params", PEND_P)
    return ss.simulate(1, **kw)


def tau_in(fn):
    return {pend()[2]: fn}


def close(value, expected, atol=1e-6):
    def check(result):
        got = value(result)
        np.testing.assert_allclose(got, expected, atol=atol)
    return check


def _raise_after(tt):
    if tt > 0.5:
        raise RuntimeError("sensor offline")
    return 0.0


def _g04():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    ss = ds.Lagrangian(x**2 * x.diff(t) ** 2 / 2, k * x**2 / 2).equations().state_space()
    return ss.simulate(5.0, x0={x: 1.0, "x_dot": -1.0}, params={"k": 1.0})


def _a88():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    ss = ds.Lagrangian(x.diff(t) ** 2 / 2, sp.sqrt(k**2) * x**2 / 2).equations().state_space()
    return ss.simulate(3.0, x0={x: 1.0, "x_dot": 0.0}, params={"k": -1.0}, t_eval=[3.0])


def _b29(method):
    """A ball stopped dead on the floor (reset h' = 0) must not fall through it."""
    def run():
        ss, h = fall()
        floor = ds.Event(h, direction=-1, reset={h.diff(t): 0})
        try:
            res = ss.simulate(3.0, x0={h: 1.0, "h_dot": 0.0}, params={"g": 9.81},
                              events=[floor], method=method)
        except ds.SimulationError as exc:  # Zeno / chatter: a clear stop is fine
            res = exc.result
        return res
    return run


def _b29_check(res):
    assert len(res.events) >= 1
    assert res["h"].min() > -1e-6  # never through the floor (it fell through to -101)


def _g05():
    ss, h = fall()
    ev = ds.Event(h, direction=-1, reset={"h_dot": -0.5 * h.diff(t)}, name="Bodenkontakt ✓")
    return ss.simulate(1.0, x0={h: 1.0, "h_dot": 0.0}, params={"g": 9.81}, events=[ev],
                       rtol=1e-10, atol=1e-12)


def _g05_check(res):
    e0 = res.events[0]
    assert e0.name == "Bodenkontakt ✓"
    assert e0.t == pytest.approx(np.sqrt(2 / 9.81), abs=1e-9)
    assert e0.after["h_dot"] == pytest.approx(-0.5 * e0.before["h_dot"])


def _e03():
    return ds.StateSpace([], []).simulate(1.0, x0={})


def _e04():
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-x], [x], outputs={"clock": ds.t * 2})
    return ss.simulate(1.0, x0={x: 1.0}, t_eval=[0.5, 1.0])


def _e01():
    res = dec()
    with pytest.raises(KeyError, match="'y' is not a state, output or input.*it has x"):
        res["y"]
    return res


def _batch_raising_input():
    ss, x, F = osc()

    def bad(tt):
        raise RuntimeError("sensor table missing")

    return ss.simulate(1, x0={x: np.array([1.0, 2.0]), "x_dot": 0.0}, inputs={F: bad},
                       params={"m": 1, "k": 1.0, "c": 0}, t_eval=[0, 1])


ROWS = [
    # ---- class 3 (silently wrong) and 4 (hangs) first --------------------------------------
    Case("A57", "simulate(inf): hung in C", lambda: dec(float("inf")), ds.ModelError,
         r"end time t_end must be finite.*never ends"),
    Case("A59", "t_span='12' ran t in [1, 2]", lambda: dec("12"), ds.ModelError,
         r"t_span.*numbers.*'12'"),
    Case("A64", "NaN in t_eval cut the result silently", lambda: dec(t_eval=[0, 0.25, np.nan, 1]),
         ds.ModelError, r"t_eval\[2\] is NaN"),
    Case("A69", "rtol = atol = inf abandoned accuracy", lambda: dec(10, rtol=np.inf, atol=np.inf),
         ds.ModelError, r"rtol must be a finite positive"),
    Case("A69b", "atol = inf", lambda: dec(10, atol=np.inf), ds.ModelError,
         r"atol must be a finite positive"),
    Case("A73", "max_step = -1 ignored", lambda: dec(max_step=-1e-3), ds.ModelError,
         r"max_step must be a positive number"),
    Case("A73b", "max_step = NaN ignored", lambda: dec(max_step=np.nan), ds.ModelError,
         r"max_step is NaN"),
    Case("A82", "x0 gives x twice (coordinate and name)", lambda: dec(x0={decay()[1]: 1.0,
         "x": 2.0}), ds.ModelError, r"x0 gives state x twice"),
    Case("A88", "negative value for a positive parameter SymPy simplified with", _a88,
         ds.ParameterError, r"parameter k is declared positive.*-1.*negative"),
    Case("B03", "pulse(period=1e-9) over 10 s: 2e10 edges listed in Python",
         lambda: oscs(10, inputs={osc()[2]: ds.signals.pulse(1.0, period=1e-9)}), TooManyEdges,
         r"about 2e\+10 edges.*more than 10,000,000"),
    Case("B03b", "a pulse with more edges than max_steps",
         lambda: oscs(10, inputs={osc()[2]: ds.signals.pulse(1.0, period=1e-5)}), ds.ModelError,
         r"1,999,999 edges in \[0, 10\].*raise max_steps \(now 1,000,000\)"),
    Case("B04", "step(at=NaN) gave a zero input", lambda: ds.signals.step(1.0, at=np.nan),
         ValueError, r"step: at must be finite"),
    Case("B29R45", "ball stopped dead on the floor (RK45)", _b29("RK45"), check=_b29_check),
    Case("B29D8", "ball stopped dead on the floor (DOP853)", _b29("DOP853"), check=_b29_check),
    Case("B29Rad", "ball stopped dead on the floor (Radau)", _b29("Radau"), check=_b29_check),
    Case("B29", "ball stopped dead on the floor (auto)", _b29("auto"), check=_b29_check),
    Case("D02", "batch: unsorted t_eval", lambda: oscb(2, t_eval=[0.0, 1.0, 0.5, 2.0]),
         ds.ModelError, r"t_eval must be increasing: t_eval\[2\] = 0.5"),
    Case("D03", "batch: t_eval beyond t_end gave NaN", lambda: oscb(1, t_eval=[0.0, 0.5, 3.0]),
         ds.ModelError, r"t_eval\[2\] = 3 lies outside the time span \[0, 1\]"),
    Case("D10", "batch: an input function that raises was swallowed", _batch_raising_input,
         ds.SimulationError, r"2 of 2 batch members failed: member 0: the input function for F "
         r"raised RuntimeError\('sensor table missing'\)"),
    # ---- class 2 (unclear errors) ----------------------------------------------------------
    Case("A58", "t0 = -inf", lambda: dec((-np.inf, 1.0)), ds.ModelError,
         r"start time t0 must be finite"),
    Case("A63", "t_eval empty", lambda: dec(t_eval=[]),
         check=lambda r: (len(r.t) == 0 and "0 points" in repr(r)) or pytest.fail(repr(r))),
    Case("A66", "t_eval 2-D", lambda: dec(t_eval=[[0, 0.5], [0.6, 1.0]]), ds.ModelError,
         r"t_eval must be a 1-D sequence.*\(2, 2\)"),
    Case("A68", "rtol = NaN", lambda: dec(rtol=np.nan), ds.ModelError, r"rtol is NaN"),
    Case("A70", "rtol given as a string", lambda: dec(rtol="1e-6"), ds.ModelError,
         r"rtol must be a number, not the string '1e-6'"),
    Case("A72", "max_steps = 0", lambda: dec(max_steps=0), ds.ModelError,
         r"max_steps must be a positive whole number, not 0"),
    Case("A74", "max_step tiny (1e-300)", lambda: dec(max_step=1e-300), ds.ModelError,
         r"max_step = 1e-300 needs .* steps.*max_steps"),
    Case("A75", "first_step negative", lambda: dec(first_step=-1.0), ds.ModelError,
         r"first_step must be a positive number"),
    Case("A75b", "first_step larger than the span is clamped",
         lambda: dec(first_step=100.0, t_eval=[1.0], rtol=1e-9, atol=1e-12),
         check=close(lambda r: r["x"][-1], np.exp(-1), atol=1e-8)),
    Case("A79", "x0 value a non-numeric string",
         lambda: pends(x0={pend()[1]: "abc", "theta_dot": 0}, inputs=tau_in(0)),
         ds.ModelError, r"x0 of theta must be a number, not the string 'abc'"),
    Case("A80", "x0 value complex", lambda: pends(x0={pend()[1]: 1 + 2j, "theta_dot": 0},
         inputs=tau_in(0)), ds.ModelError, r"x0 of theta must be a real number"),
    Case("A81", "x0 value a SymPy symbol", lambda: pends(x0={pend()[1]: sp.Symbol("a"),
         "theta_dot": 0}, inputs=tau_in(0)), ds.ModelError, r"x0 of theta must be a real number"),
    Case("A85", "params value NaN", lambda: pends(inputs=tau_in(0), params={**PEND_P, "g": np.nan}),
         ds.ParameterError, r"parameter g is nan"),
    Case("A86", "params value inf", lambda: pends(inputs=tau_in(0), params={**PEND_P, "g": np.inf}),
         ds.ParameterError, r"parameter g is inf"),
    Case("A95", "input function returning NaN after t = 0.5",
         lambda: pends(inputs=tau_in(lambda tt: float("nan") if tt > 0.5 else 0.0)),
         ds.SimulationError, r"input function for tau returned nan at t = 0.5"),
    Case("A96", "an input given as NaN", lambda: pends(inputs=tau_in(float("nan"))), ValueError,
         r"signal for input tau: constant: value must be finite, not nan"),
    Case("B02", "pulse(period=NaN)", lambda: ds.signals.pulse(1.0, period=np.nan), ValueError,
         r"pulse: period must be finite"),
    Case("B05", "step(amplitude=inf)", lambda: ds.signals.step(np.inf, at=1.0), ValueError,
         r"step: amplitude must be finite"),
    Case("B07", "table with a NaN time", lambda: ds.signals.table([0.0, np.nan, 2.0], [0, 1, 2]),
         ValueError, r"table times\[1\] is nan"),
    Case("B09", "sine(frequency='fast')", lambda: ds.signals.sine(1.0, frequency="fast"),
         ValueError, r"sine: frequency must be a real number, not 'fast'"),
    Case("B11", "sine(frequency=inf)", lambda: ds.signals.sine(1.0, frequency=np.inf),
         ValueError, r"sine: frequency must be finite"),
    Case("B11b", "ramp(at=inf)", lambda: ds.signals.ramp(1.0, at=np.inf), ValueError,
         r"ramp: at must be finite"),
    Case("B21", "event reset keyed by a new Symbol named like a state",
         lambda: oscs(2, events=[ds.Event(osc()[1], direction=-1,
                                          reset={sp.Symbol("x_dot"): 0})]),
         ds.ModelError, r"keyed by a new symbol x_dot, not by the state x_dot.*'x_dot'"),
    Case("B23", "event expression given as a string", lambda: ds.Event("x - 0.5"), ValueError,
         r"Event expression 'x - 0.5' is a string"),
    Case("B25", "event terminal='no'", lambda: ds.Event(osc()[1], terminal="no"), ValueError,
         r"terminal must be True or False, not 'no'"),
    Case("B26", "event reset to NaN", lambda: ds.Event(osc()[1], reset={"x_dot": sp.nan}),
         ValueError, r"sets x_dot to nan"),
    Case("B27", "events= a single Event (accepted as a list of one)",
         lambda: oscs(2, events=ds.Event(osc()[1], direction=-1, terminal=True)),
         check=close(lambda r: r.t[-1], np.pi / 4, atol=1e-6)),
    Case("D01", "batch arrays of different lengths",
         lambda: oscs(x0={osc()[1]: np.array([1.0, 2.0, 3.0]), "x_dot": 0},
                      params={"m": 1, "k": np.array([1.0, 2.0]), "c": 0}),
         ds.ModelError, r"different lengths \(x0 of x: 3, parameter k: 2\)"),
    Case("D04", "batch: workers=-1", lambda: oscb(workers=-1), ds.ModelError,
         r"workers must be a positive whole number"),
    Case("D05", "batch: empty arrays", lambda: oscs(x0={osc()[1]: np.array([]), "x_dot": 0}),
         ds.ModelError, r"x0 of x is an empty array"),
    Case("D06", "batch: one member with a NaN parameter",
         lambda: oscs(params={"m": 1, "k": np.array([1.0, np.nan]), "c": 0}), ds.ParameterError,
         r"parameter k is nan \(batch member 1\)"),
    Case("D07", "batch: 2-D params value", lambda: oscs(params={"m": 1, "k": np.ones((2, 2)),
         "c": 0}), ds.ParameterError, r"parameter k must be a number or a 1-D array.*\(2, 2\)"),
    Case("B31", "events with array-valued x0 (a batch): they act in every member",
         lambda: oscs(2, x0={osc()[1]: np.array([1.0, 2.0]), "x_dot": 0},
                      events=[ds.Event(osc()[1], direction=-1, terminal=True)],
                      t_eval=[0.0, 0.5, 1.0]),
         check=lambda b: (b.status == ["terminal event"] * 2 and np.isnan(b["x"][:, 2]).all()
                          and np.allclose(b["x"][:, 1], [np.cos(1.0), 2 * np.cos(1.0)]))
         or pytest.fail(f"{b.status} {b['x']}")),
    # ---- class 1 and legitimate inputs: pin the good behaviour -----------------------------
    Case("A53", "params value given as a numeric string", lambda: pends(inputs=tau_in(0),
         params={**PEND_P, "g": "9.81"}), check=lambda r: r.status == "ok" or pytest.fail()),
    Case("A54", "t_end = 0", lambda: dec(0.0), ds.ModelError,
         r"end time 0.0 must come after the start time 0.0"),
    Case("A55", "(t0, t_end) = (5, 1)", lambda: dec((5, 1)), ds.ModelError,
         r"end time 1.0 must come after the start time 5.0"),
    Case("A56", "t_end = NaN", lambda: dec(np.nan), ds.ModelError, r"end time t_end is NaN"),
    Case("A57c", "t_end = 1e300 (finite, huge)", lambda: dec(1e300),
         check=lambda r: r.status == "ok" or pytest.fail()),
    Case("A60", "t_span = (0, 1, 2)", lambda: dec((0, 1, 2)), ds.ModelError,
         r"t_span is t_end or \(t0, t_end\); got 3 values"),
    Case("A61", "t_eval unsorted", lambda: dec(t_eval=[0.5, 0.2]), ds.ModelError,
         r"t_eval must be increasing"),
    Case("A62", "t_eval outside the span", lambda: dec(t_eval=[0.5, 2.0]), ds.ModelError,
         r"t_eval\[1\] = 2 lies outside the time span"),
    Case("A65", "t_eval scalar", lambda: dec(t_eval=0.5),
         check=close(lambda r: r["x"], [np.exp(-0.5)], atol=1e-6)),
    Case("A67", "rtol negative", lambda: dec(rtol=-1e-6), ds.ModelError,
         r"rtol must be a finite positive number"),
    Case("A71", "method unknown", lambda: dec(method="euler"), ds.ModelError,
         r"method 'euler' is not known; use one of auto, RK45, DOP853, Radau, expm"),
    Case("A76", "x0 missing a state", lambda: pends(x0={pend()[1]: 1.0}, inputs=tau_in(0)),
         ds.ModelError, r"no initial value for state\(s\) theta_dot"),
    Case("A77", "x0 with an unknown key", lambda: pends(x0={pend()[1]: 1.0, "theta_dot": 0,
         "phi": 0}, inputs=tau_in(0)), ds.ModelError, r"x0 key 'phi' is not a state"),
    Case("A78", "x0 value NaN", lambda: pends(x0={pend()[1]: np.nan, "theta_dot": 0},
         inputs=tau_in(0)), ds.ModelError, r"x0 of theta is nan"),
    Case("A83", "params missing one", lambda: pends(inputs=tau_in(0), params={"m": 1, "l": 1,
         "c": 0}), ds.ParameterError, r"numeric values are needed for parameter\(s\) g"),
    Case("A84", "params with an unknown name", lambda: pends(inputs=tau_in(0),
         params={**PEND_P, "gravity": 1}), ds.ParameterError, r"'gravity'.*not a parameter"),
    Case("A87", "params value a string", lambda: pends(inputs=tau_in(0),
         params={**PEND_P, "m": "1.0"}), check=lambda r: r.status == "ok" or pytest.fail()),
    Case("A89", "inputs missing", lambda: pends(), ds.ModelError, r"no signal for tau"),
    Case("A90", "inputs with unknown key", lambda: pends(inputs={pend()[2]: 0, "force": 1}),
         ds.ModelError, r"'force' is not an input of this model; its inputs are tau"),
    Case("A91", "inputs value a non-numeric string", lambda: pends(inputs=tau_in("big")),
         TypeError, r"'big' is not an input signal"),
    Case("A92", "input function that raises", lambda: pends(inputs=tau_in(_raise_after)),
         ds.SimulationError, r"input function for tau raised RuntimeError\('sensor offline'\)"),
    Case("A93", "input function returning a string", lambda: pends(inputs=tau_in(lambda tt:
         "1.0x")), ds.SimulationError, r"input function for tau raised ValueError"),
    Case("A94", "input function with no argument", lambda: pends(inputs=tau_in(lambda: 1.0)),
         ds.SimulationError, r"input function for tau raised TypeError"),
    Case("B01", "pulse(period=0)", lambda: ds.signals.pulse(1.0, period=0), ValueError,
         r"pulse needs period > 0"),
    Case("B06", "table with unsorted times", lambda: ds.signals.table([0, 2, 1], [0, 1, 2]),
         ValueError, r"table times must increase strictly"),
    Case("B08", "table with 1 point", lambda: ds.signals.table([0], [1]), ValueError,
         r"table needs two 1-D sequences"),
    Case("B10", "signal + string", lambda: ds.signals.step(1.0) + "a", TypeError,
         r"'a' is not an input signal"),
    Case("B12", "table with 200000 points: one step per knot",
         lambda: oscs(inputs={osc()[2]: ds.signals.table(np.linspace(0, 1, 200_000),
                                                         np.linspace(0, 1, 200_000))}),
         check=lambda r: r.stats["steps"] < 200_100 or pytest.fail(str(r.stats))),
    Case("B20", "event reset of an unknown state",
         lambda: oscs(2, events=[ds.Event(osc()[1], reset={"y": 0})]), ds.ModelError,
         r"key 'y' is not a state"),
    Case("B22", "event direction = 2", lambda: ds.Event(osc()[1], direction=2), ValueError,
         r"direction must be -1, 0 or \+1, not 2"),
    Case("B24", "event with an undeclared symbol",
         lambda: oscs(2, events=[ds.Event(osc()[1] - sp.Symbol("x_lim"))]), ds.ParameterError,
         r"parameter\(s\) x_lim"),
    Case("B28", "event zero at t0 and terminal: stops at the first crossing",
         lambda: oscs(2, x0={osc()[1]: 0.0, "x_dot": 1.0},
                      events=[ds.Event(osc()[1], terminal=True)]),
         check=close(lambda r: r.t[-1], np.pi / 2, atol=1e-6)),
    Case("B30", "bouncing ball to rest (Zeno)",
         lambda: fall()[0].simulate(30, x0={fall()[1]: 1, "h_dot": 0}, params={"g": 9.81},
                                    events=[ds.Event(fall()[1], direction=-1,
                                                     reset={"h_dot": -0.8 * fall()[1].diff(t)})]),
         ds.SimulationError, r"Zeno"),
    Case("D08", "batch: rtol negative", lambda: oscb(rtol=-1), ds.ModelError,
         r"rtol must be a finite positive"),
    Case("D09", "batch: t_eval empty", lambda: oscb(t_eval=[]),
         check=lambda b: b["x"].shape == (2, 0) or pytest.fail(str(b["x"].shape))),
    Case("D11", "batch hand-over keeps max_step",
         lambda: oscs(x0={osc()[1]: np.array([1.0, 2.0]), "x_dot": 0}, max_step=1e-2,
                      t_eval=[0, 1]),
         check=lambda b: (b.stats["steps"] >= 100).all() or pytest.fail(str(b.stats["steps"]))),
    Case("E01", "result lookup of an unknown name", _e01,
         check=lambda r: r.status == "ok" or pytest.fail()),
    Case("E02", "inputs for a model with none", lambda: dec(inputs={None: 1}), ds.ModelError,
         r"None is not an input of this model; its inputs are none"),
    Case("E03", "a model with no states", _e03, check=lambda r: r.states.shape[1] == 0
         or pytest.fail()),
    Case("E04", "an output of time only", _e04, check=close(lambda r: r["clock"], [1.0, 2.0])),
    Case("G04", "mass matrix that becomes singular during the run", _g04, ds.SimulationError,
         r"step size fell below.*singular mass matrix"),
    Case("G05", "unicode event name, reset keyed by the state's name", _g05, check=_g05_check),
    Case("H8s1", "a relay whose off threshold exceeds its on threshold",
         lambda: ds.relay(sp.Symbol("e"), on=0.0, off=1.0, name="r"), ds.ModelError,
         r"relay r: off = 1 exceeds on = 0"),
    Case("H8s2", "a stop whose lower bound exceeds its upper one",
         lambda: ds.Stop("x", lower=1, upper=0, name="end"), ds.ModelError,
         r"end: lower = 1 exceeds upper = 0"),
    Case("H8s3", "an initial state beyond a stop", lambda: _ball(x0_h=-0.1),
         ds.SimulationError, r"beyond the stop of floor \(lower\): its gap h is negative"),
    Case("H8s4", "a restitution parameter above 1", lambda: _ball(e=1.5), ds.ParameterError,
         r"restitution of floor \(lower\) is e = 1\.5, outside \[0, 1\]"),
    Case("H8s5", "symbolic friction levels with Fs < Fc given at simulation", _h8s5,
         ds.ParameterError, r"static level Fs is below the Coulomb level Fc.*Fc = 0\.5, Fs = 0\.2"),
    Case("H8s6", "a bouncing ball on ds.Stop comes to rest at the accumulation time",
         lambda: _ball(e=0.8, t_end=6.0),
         check=close(lambda r: [e.t for e in r.events if e.name.startswith("rest")][0],
                     np.sqrt(2 / 9.81) * 1.8 / 0.2, atol=1e-9)),
]

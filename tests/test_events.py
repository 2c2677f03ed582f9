"""Events and switching surfaces under every method: impact times of a bouncing ball, a
terminal event, Coulomb friction's turning points, a ball stopped dead on the floor (it
must stay there), an event exactly on an input edge, and batches refuse events by name."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t
METHODS = ["RK45", "DOP853", "Radau", "auto"]


@pytest.fixture(scope="module")
def ball():
    h = ds.coordinates("h")
    g, e = ds.parameters("g e")
    return ds.Newton([h.diff(t, 2) + g], [h]).equations().state_space(), h, g, e


@pytest.mark.parametrize("method", METHODS)
def test_bouncing_ball_impacts_at_the_times_of_free_fall(ball, method):
    # Falling from 1 m: first impact at sqrt(2/g); each bounce leaves with e times the
    # impact speed v and lands 2 v / g later.
    ss, h, g, e = ball
    bounce = ds.Event(h, direction=-1, reset={h.diff(t): -e * h.diff(t)}, name="impact")
    res = ss.simulate(3.0, x0={h: 1.0, "h_dot": 0.0}, params={g: 9.81, e: 0.8},
                      events=[bounce], method=method, rtol=1e-10, atol=1e-12)
    v, exact = np.sqrt(2 * 9.81), [np.sqrt(2 / 9.81)]
    for _ in range(len(res.events) - 1):
        v *= 0.8
        exact.append(exact[-1] + 2 * v / 9.81)
    assert len(res.events) >= 5
    np.testing.assert_allclose([ev.t for ev in res.events], exact, atol=1e-8)
    assert res["h"].min() > -1e-9


@pytest.mark.parametrize("method", METHODS)
def test_ball_stopped_dead_on_the_floor_never_falls_through(ball, method):
    # reset h' = 0 leaves the ball on its surface h = 0 with gravity pulling it down: the
    # event must fire again as it starts to sink (it fell to h = -101 before), so the run
    # either holds the ball at the floor or stops with a clear Zeno/chatter error.
    ss, h, g, e = ball
    floor = ds.Event(h, direction=-1, reset={h.diff(t): 0})
    with pytest.raises(ds.SimulationError, match="Zeno") as info:
        ss.simulate(3.0, x0={h: 1.0, "h_dot": 0.0}, params={g: 9.81}, events=[floor],
                    method=method)
    part = info.value.result
    assert part.t[-1] == pytest.approx(np.sqrt(2 / 9.81), abs=1e-3)
    assert part["h"].min() > -1e-6


@pytest.mark.parametrize("method", METHODS)
def test_terminal_event_stops_where_the_state_crosses(method):
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([2 * (u - x)], [x], inputs=[u])  # x = 1 - exp(-2 t)
    stop = ds.Event(x - 0.5, direction=1, terminal=True)
    res = ss.simulate(10, x0={x: 0.0}, inputs={u: 1.0}, events=[stop], method=method,
                      rtol=1e-10, atol=1e-12)
    assert res.status == "terminal event"
    assert res.t[-1] == pytest.approx(np.log(2.0) / 2, abs=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_coulomb_friction_turning_points_fall_by_2Fc_over_K(method):
    # M x'' + K x + Fc sign(x') = 0: each half cycle is a harmonic one about -+Fc/K, so the
    # amplitude falls by 2 Fc / K per half cycle.
    x = ds.coordinates("x")
    M, K, Fc = ds.parameters("M K F_c")
    ss = ds.Newton([M * x.diff(t, 2) + K * x + Fc * sp.sign(x.diff(t))], [x]).equations()\
        .state_space()
    res = ss.simulate(12, x0={x: 1.0, x.diff(t): 0.0}, params={M: 1.0, K: 1.0, Fc: 0.05},
                      method=method, rtol=1e-10, atol=1e-12)
    turning = [s.before["x"] for s in res.switches]
    expected = [(-1) ** (k + 1) * (1.0 - 2 * 0.05 * (k + 1)) for k in range(len(turning))]
    assert len(turning) >= 3
    np.testing.assert_allclose(turning, expected, atol=1e-7)


@pytest.mark.parametrize("method", METHODS)
def test_event_exactly_on_an_input_edge_fires_once(method):
    # x' = u with u on for the first half of each second: x reaches 0.5 at the edge t = 0.5
    # (the step ends there) and stays there until t = 1. The rising event x = 0.5 fires
    # once: at 0.5, or at 1.0 where x leaves the plateau when rounding left x(0.5) a hair
    # below 0.5; never repeatedly along the plateau, and the run goes on past the edge.
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([u], [x], inputs=[u])
    ev = ds.Event(x - 0.5, direction=1, name="half")
    res = ss.simulate(1.5, x0={x: 0.0}, inputs={u: ds.signals.pulse(1.0, period=1.0)},
                      events=[ev], method=method)
    assert len(res.events) == 1
    assert min(abs(res.events[0].t - 0.5), abs(res.events[0].t - 1.0)) < 1e-9
    assert res["x"][-1] == pytest.approx(1.0, abs=1e-12)


def test_a_batch_with_events_is_refused_naming_the_event(ball):
    ss, h, g, e = ball
    with pytest.raises(ds.ModelError, match=r"events are not supported in a batch \(event "
                                            r"floor\)"):
        ss.simulate(1.0, x0={h: np.array([1.0, 2.0]), "h_dot": 0.0}, params={g: 9.81, e: 0.5},
                    events=[ds.Event(h, direction=-1, name="floor")])

"""Events and switching surfaces under every method: impact times of a bouncing ball, a
terminal event, Coulomb friction's turning points, a ball stopped dead on the floor (it
must stay there), an event exactly on an input edge, and events in batches."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import METHODS

t = ds.t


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
    assert "ds.Stop" in str(info.value)  # a bounce written as an event: a contact fits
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


def test_events_act_in_every_member_of_a_batch(ball):
    # Balls dropped from 1 m and 2 m bounce (e = 0.8) at their own times; each member of the
    # batch equals its own run. A terminal floor stops each member at its first impact,
    # sqrt(2 h0 / g), leaving NaN at the later times.
    ss, h, g, e = ball
    bounce = ds.Event(h, direction=-1, reset={h.diff(t): -e * h.diff(t)})
    te = np.linspace(0, 2, 41)
    kw = dict(params={g: 9.81, e: 0.8}, rtol=1e-10, atol=1e-12, t_eval=te)
    batch = ss.simulate(2.0, x0={h: np.array([1.0, 2.0]), "h_dot": 0.0}, events=[bounce], **kw)
    for k, h0 in enumerate((1.0, 2.0)):
        one = ss.simulate(2.0, x0={h: h0, "h_dot": 0.0}, events=[bounce], **kw)
        np.testing.assert_allclose(batch["h"][k], one["h"], atol=1e-12)
    floor = ds.Event(h, direction=-1, terminal=True)
    stopped = ss.simulate(2.0, x0={h: np.array([1.0, 2.0]), "h_dot": 0.0}, events=[floor],
                          **{**kw, "params": {g: 9.81}})
    assert stopped.status == ["terminal event", "terminal event"] and stopped.failed == []
    for k, h0 in enumerate((1.0, 2.0)):
        landed = te > np.sqrt(2 * h0 / 9.81)
        assert np.isnan(stopped["h"][k][landed]).all()
        assert not np.isnan(stopped["h"][k][~landed]).any()


@pytest.fixture(scope="module")
def coulomb_block():
    # m x'' = F - k sign(x'): a block pushed by F against Coulomb friction k
    x = ds.coordinates("x")
    m, k = ds.parameters("m k_Fc")
    F = ds.inputs("F")
    v = x.diff(t)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F - k * sp.sign(v))], [x]).equations()\
        .state_space()
    return ss, x, F, m, k


@pytest.mark.parametrize("method", METHODS)
def test_a_block_that_comes_to_rest_under_friction_is_not_driven_away(coulomb_block, method):
    # From v = 1 with k = 0.5 the block stops at t = 2 after 1 m (v0^2 / (2 k/m)) and must
    # stay: friction then balances the (zero) push, a Filippov sliding mode on v = 0. The
    # held mode made it accelerate back up to v = 1 by t = 4 with status ok.
    ss, x, F, m, k = coulomb_block
    res = ss.simulate(6.0, x0={x: 0.0, "x_dot": 1.0}, inputs={F: 0.0}, params={m: 1, k: 0.5},
                      method=method, rtol=1e-10, atol=1e-12)
    assert res.status == "ok"
    slide = [e for e in res.events if e.name == "slide on x_dot = 0"]
    assert len(slide) == 1 and slide[0].t == pytest.approx(2.0, abs=1e-9)
    after = res.t >= slide[0].t
    assert np.all(np.abs(res["x"][after] - 1.0) <= 1e-9)
    assert np.all(np.abs(res["x_dot"][after]) <= 1e-12)
    assert abs(res["x_dot"]).max() <= 1.0 + 1e-12
    # a push below the friction limit at rest: held from the start, exactly
    held = ss.simulate(6.0, x0={x: 0.0, "x_dot": 0.0}, inputs={F: 0.3}, params={m: 1, k: 0.5},
                       method=method)
    assert held.status == "ok" and np.all(held["x"] == 0.0) and np.all(held["x_dot"] == 0.0)
    # at rest with no force at all: it stays put
    rest = ss.simulate(6.0, x0={x: 0.0, "x_dot": 0.0}, inputs={F: 0.0}, params={m: 1, k: 0.5},
                       method=method)
    assert np.all(rest["x_dot"] == 0.0)
    # a push above the limit from rest: a = (F - k)/m
    push = ss.simulate(2.0, x0={x: 0.0, "x_dot": 0.0}, inputs={F: 0.7}, params={m: 1, k: 0.5},
                       method=method, t_eval=[2.0])
    assert push["x_dot"][-1] == pytest.approx(0.4, abs=1e-9)


def test_a_terminal_event_on_a_switching_surface_stops_the_run_there(coulomb_block):
    ss, x, F, m, k = coulomb_block
    stop = ds.Event(x.diff(t), direction=-1, terminal=True, name="stopped")
    res = ss.simulate(6.0, x0={x: 0.0, "x_dot": 1.0}, inputs={F: 0.0}, params={m: 1, k: 0.5},
                      events=[stop])
    assert res.status == "terminal event" and res.t[-1] == pytest.approx(2.0, abs=1e-9)


def test_an_event_an_input_jump_carries_across_zero_fires_at_the_edge():
    """g = u - 1/2 with u a step from 0 to 1 at t = 0.5 never passes through 0 inside a
    step: it jumps across it at the breakpoint. It fires there (it was missed, status ok);
    with direction +1 and a reset x := 0 on a pulse, once per rising edge."""
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([sp.Integer(1)], [x], [u])
    stop = ds.Event(u - sp.Rational(1, 2), terminal=True)
    res = ss.simulate(1.0, x0={x: 0.0}, inputs={u: ds.signals.step(1.0, at=0.5)},
                      events=[stop])
    assert res.status == "terminal event" and res.t[-1] == 0.5
    assert [e.t for e in res.events] == [0.5] and res["x"][-1] == pytest.approx(0.5)
    rising = ds.Event(u - sp.Rational(1, 2), direction=1, reset={x: 0})
    res = ss.simulate(1.05, x0={x: 0.0}, events=[rising],
                      inputs={u: ds.signals.pulse(1.0, period=0.25, duty=0.5, at=0.1)})
    assert [e.t for e in res.events] == pytest.approx([0.1, 0.35, 0.6, 0.85], abs=1e-12)
    assert res["x"][-1] == pytest.approx(1.05 - 0.85, abs=1e-12)

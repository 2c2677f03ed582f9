"""Events whose reset moves the state off, onto or along their surface, under every method.

After a reset the next crossing of an event function must be judged from the function's
real value at the new state: integrate-and-fire neurons and wrap-around angles (reset far
below the threshold) fire again and again, a teleporting ball lands again, a particle
reset exactly onto a wall leaves it, and a ball stopped dead on the floor never falls
through it. An event exactly at t_end is listed under every method, and events that
coincide are all recorded. Every expected time is a closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import METHODS

t = ds.t
TIGHT = dict(rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("direction", [0, 1])
def test_integrate_and_fire_spikes_every_ln2(method, direction):
    # v' = I - v from v = 0 reaches v = 1 when 2 (1 - exp(-t)) = 1, t = ln 2 (I = 2); the
    # reset to v = 0 starts the same charge again: spikes at k ln 2, 14 of them in 10 s.
    # (It was a false Zeno error at the first spike with direction 0, every spike after
    # the first lost with direction +1.)
    v = sp.Symbol("v", real=True)
    current = ds.parameters("I")
    ss = ds.StateSpace([current - v], [v])
    res = ss.simulate(10.0, x0={v: 0.0}, params={current: 2.0}, method=method,
                      events=[ds.Event(v - 1, direction, reset={v: 0.0})], **TIGHT)
    assert res.status == "ok"
    times = [ev.t for ev in res.events]
    assert len(times) == 14
    np.testing.assert_allclose(times, np.log(2.0) * np.arange(1, 15), atol=1e-8)
    assert res["v"].max() <= 1.0 + 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_wrap_around_reset_below_the_threshold_fires_every_lap(method):
    # th' = 1 + th/100 takes 100 ln((1 + b/100) / (1 + a/100)) from th = a to th = b: the
    # first crossing of th = 1 at 100 ln 1.01, then one every 100 ln(1.01/1.008) (~0.2 s)
    # after each reset to 0.8; th never exceeds 1. It was 1 event and th = 2.84 at 3 s.
    th = sp.Symbol("th", real=True)
    ss = ds.StateSpace([1 + sp.Rational(1, 100) * th], [th])
    res = ss.simulate(3.0, x0={th: 0.0}, method=method, rtol=1e-3, atol=1e-6,
                      events=[ds.Event(th - 1, 1, reset={th: 0.8})])
    first, lap = 100 * np.log(1.01), 100 * np.log(1.01 / 1.008)
    n = int((3.0 - first) // lap) + 1
    times = [ev.t for ev in res.events]
    assert len(times) == n == 11
    np.testing.assert_allclose(times, first + lap * np.arange(n), atol=1e-4)
    assert res["th"].max() <= 1.0 + 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_constant_rate_reset_halfway_fires_every_half_unit(method):
    # th' = 1 from 0, reset to 0.5 at th = 1: crossings at 1, 1.5, 2, 2.5 (span 2.75, so
    # no crossing falls on its end); the last lap leaves th = 0.75.
    th = sp.Symbol("th", real=True)
    ss = ds.StateSpace([sp.Integer(1)], [th])
    res = ss.simulate(2.75, x0={th: 0.0}, method=method,
                      events=[ds.Event(th - 1, 1, reset={th: 0.5})], **TIGHT)
    np.testing.assert_allclose([ev.t for ev in res.events], [1.0, 1.5, 2.0, 2.5], atol=1e-9)
    assert res["th"][-1] == pytest.approx(0.75, abs=1e-9)


@pytest.fixture(scope="module")
def ball():
    h = ds.coordinates("h")
    g = ds.parameters("g")
    return ds.Newton([h.diff(t, 2) + g], [h]).equations().state_space(), h, g


@pytest.mark.parametrize("method", METHODS)
def test_teleported_ball_lands_again_after_each_fall(ball, method):
    # Dropped from 1 m and put back at rest at 1 m on every landing: each fall takes
    # sqrt(2/g), so the landings are at k sqrt(2/g).
    ss, h, g = ball
    land = ds.Event(h, -1, reset={h: 1.0, h.diff(t): 0.0})
    res = ss.simulate(2.0, x0={h: 1.0, "h_dot": 0.0}, params={g: 9.81}, events=[land],
                      method=method, **TIGHT)
    fall = np.sqrt(2 / 9.81)
    times = [ev.t for ev in res.events]
    assert len(times) == int(2.0 // fall) == 4
    np.testing.assert_allclose(times, fall * np.arange(1, 5), atol=1e-9)
    assert res["h"].min() > -1e-9


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("reset", ["velocity", "both"])
def test_ball_stopped_dead_on_the_floor_does_not_fall_through(ball, method, reset):
    # h' = 0 at h = 0 (and h = 0 written by the reset itself, onto the surface): gravity
    # pulls the ball straight back through the floor, so the event must fire again and
    # again at the landing time sqrt(2/g); the run stops there as chatter (Zeno), the
    # ball never below the floor.
    ss, h, g = ball
    hd = h.diff(t)
    values = {hd: 0} if reset == "velocity" else {h: 0, hd: 0}
    with pytest.raises(ds.SimulationError, match="Zeno") as info:
        ss.simulate(3.0, x0={h: 1.0, "h_dot": 0.0}, params={g: 9.81},
                    events=[ds.Event(h, -1, reset=values)], method=method)
    part = info.value.result
    assert part.t[-1] == pytest.approx(np.sqrt(2 / 9.81), abs=1e-3)
    assert part["h"].min() > -1e-6


@pytest.mark.parametrize("method", METHODS)
def test_particle_reset_exactly_onto_a_wall_leaves_it(method):
    # x' = s between walls at x = +-1: each hit writes x onto the wall exactly and reverses
    # s. From x = 0 with s = 1 the hits come at t = 1, 3, 5, 7, 9 (right wall first), x
    # stays in [-1, 1] and is back at 0.5 at 9.5 (a reset onto the surface must neither
    # fire again at once nor lose the next wall).
    x, s = sp.symbols("x s", real=True)
    ss = ds.StateSpace([s, sp.Integer(0)], [x, s])
    walls = [ds.Event(x - 1, reset={x: 1.0, s: -s}), ds.Event(x + 1, reset={x: -1.0, s: -s})]
    res = ss.simulate(9.5, x0={x: 0.0, s: 1.0}, events=walls, method=method, **TIGHT)
    np.testing.assert_allclose([ev.t for ev in res.events], [1, 3, 5, 7, 9], atol=1e-9)
    assert [ev.event is walls[k % 2] for k, ev in enumerate(res.events)] == [True] * 5
    assert np.abs(res["x"]).max() <= 1.0 + 1e-9
    assert res["x"][-1] == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("kind", ["level", "time"])
def test_event_exactly_at_the_end_is_listed_under_every_method(method, kind):
    # th' = 1 from 0 over [0, 1]: th - 1 and t - 1 vanish exactly at t_end = 1. Whether
    # rounding leaves th(1) a hair below or above 1 depends on the method; the event is
    # listed at 1 either way, and its reset (th -> 0) applies to the final state.
    th = sp.Symbol("th", real=True)
    ss = ds.StateSpace([sp.Integer(1)], [th])
    g = th - 1 if kind == "level" else t - 1
    res = ss.simulate(1.0, x0={th: 0.0}, method=method, events=[ds.Event(g, reset={th: 0.0})])
    assert len(res.events) == 1
    assert res.events[0].t == pytest.approx(1.0, abs=1e-12)
    assert res.events[0].before["th"] == pytest.approx(1.0, abs=1e-12)
    assert res["th"][-1] == pytest.approx(0.0, abs=1e-12)
    stop = ss.simulate(1.0, x0={th: 0.0}, method=method, events=[ds.Event(g, terminal=True)])
    assert stop.status == "terminal event" and len(stop.events) == 1


@pytest.mark.parametrize("method", METHODS)
def test_coinciding_events_are_all_recorded_with_their_resets_in_order(method):
    # th' = 1: t - 1/2 is one instant, named twice with two resets (th + 1, then th + 10
    # on the result): both are recorded at 1/2 and th(1) = 1/2 + 11 + 1/2 = 12. Two level
    # events on one surface (th - 1 and 2 th - 2) both fire at t = 1 and again at 1.75
    # after the reset to 1/4.
    th = sp.Symbol("th", real=True)
    ss = ds.StateSpace([sp.Integer(1)], [th])
    a = ds.Event(t - sp.Rational(1, 2), name="a", reset={th: th + 1})
    b = ds.Event(t - sp.Rational(1, 2), name="b", reset={th: th + 10})
    res = ss.simulate(1.0, x0={th: 0.0}, events=[a, b], method=method, t_eval=[1.0], **TIGHT)
    assert [(ev.name, ev.t) for ev in res.events] == [("a", 0.5), ("b", 0.5)]
    np.testing.assert_allclose([ev.after["th"] for ev in res.events], [1.5, 11.5], atol=1e-12)
    assert res["th"][-1] == pytest.approx(12.0, abs=1e-12)
    same = [ds.Event(th - 1, name="c"), ds.Event(2 * th - 2, name="d", reset={th: 0.25})]
    res = ss.simulate(2.0, x0={th: 0.0}, events=same, method=method, **TIGHT)
    assert [ev.name for ev in res.events] == ["c", "d", "c", "d"]
    np.testing.assert_allclose([ev.t for ev in res.events], [1, 1, 1.75, 1.75], atol=1e-12)

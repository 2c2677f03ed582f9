"""Non-smooth terms inside non-smooth terms, surfaces of time alone, impacts on stuck bodies.

The review of issue 8 found these silently wrong; each test states the motion by hand
(Filippov where a surface is slid on) and checks dynsim against it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def _run(rate, x0, t_end, grid):
    x = ds.coordinates("x")
    f = rate(x)
    ss = ds.Newton([sp.Eq(x.diff(t), f)], [x]).equations().state_space()
    # the motions are piecewise linear, so the default tolerances integrate them exactly
    return ss.simulate(t_end, x0={"x": x0}, t_eval=grid)["x"]


@pytest.mark.parametrize("rate, x0, grid, expected", [
    # sign of a saturation: x' = -1 down to x = 1, where it slides
    (lambda x: -sp.sign(ds.saturation(x - 1, -0.5, 0.5)), 1.2, [0.1, 1, 3], [1.1, 1, 1]),
    # a saturation of a sign: the rate is -1 (not the slope 10) until x = 1
    (lambda x: -ds.saturation(10 * sp.sign(x - 1), -1, 1), 2.0, [0.5, 1, 3], [1.5, 1, 1]),
    # a sign of a Max: Max(x - 1, (x - 1)/2) has the sign of x - 1
    (lambda x: -sp.sign(sp.Max(x - 1, (x - 1) / 2)), 2.0, [0.5, 1, 3], [1.5, 1, 1]),
    # a sign of a dead zone: zero inside the band, so the motion stops at x = 1.5
    (lambda x: -sp.sign(ds.dead_zone(x - 1, -0.5, 0.5)), 2.0, [0.25, 0.5, 3], [1.75, 1.5, 1.5]),
    # a Max of a sign: the rate is max(-1, -2) = -1 until x = 1
    (lambda x: sp.Max(-1, -2 * sp.sign(x - 1)), 2.0, [0.5, 1, 3], [1.5, 1, 1]),
])
@pytest.mark.slow
def test_nested_non_smooth_terms_follow_the_modes_inside_them(rate, x0, grid, expected):
    np.testing.assert_allclose(_run(rate, x0, 3.0, grid), expected, atol=1e-9)


def test_a_relay_of_a_saturation_is_a_triangle_wave_between_its_thresholds():
    # x' = -relay(sat(x - 1)) from 2: down at rate 1 to x = 0.9 (sat = off), then up to 1.1
    x = _run(lambda x: -ds.relay(ds.saturation(x - 1, -0.5, 0.5), on=0.1, off=-0.1,
                                 name="r_sat"), 2.0, 3.0, [1.1, 1.2, 1.3, 1.4, 1.5])
    np.testing.assert_allclose(x, [0.9, 1.0, 1.1, 1.0, 0.9], atol=1e-9)


@pytest.mark.parametrize("rate, exact", [
    # int_0^10 sign(sin t) dt = pi - pi + pi - (10 - 3 pi) = 4 pi - 10
    (lambda: sp.sign(sp.sin(t)), 4 * math.pi - 10),
    # int_0^10 max(sin t, 0) dt = 2 (on [0, pi]) + 2 (on [2 pi, 3 pi]) = 4
    (lambda: sp.Max(sp.sin(t), 0), 4.0),
    # int of min(sin t, 1/2): sin t where it is below 1/2, 1/2 on [pi/6, 5 pi/6] and on
    # [pi/6 + 2 pi, 5 pi/6 + 2 pi]: 1 - cos 10 - 2 (cos(pi/6) - cos(5 pi/6)) + 2 pi/3
    (lambda: sp.Min(sp.sin(t), sp.Rational(1, 2)),
     1 - math.cos(10) - 4 * math.cos(math.pi / 6) + 2 * math.pi / 3),
])
def test_surfaces_of_time_alone_switch_at_every_crossing(rate, exact):
    # a step that is exact for a constant rate may span several crossings: each is taken
    y = ds.coordinates("y")
    ss = ds.Newton([sp.Eq(y.diff(t), rate())], [y]).equations().state_space()
    res = ss.simulate(10.0, x0={"y": 0.0}, t_eval=[10.0], rtol=1e-10, atol=1e-12)
    assert res["y"][-1] == pytest.approx(exact, abs=1e-7)


@pytest.mark.slow
def test_a_plastic_gear_impact_moves_a_body_held_by_static_friction():
    # a turns under a unit torque through the play 0.1 (a = t^2/2 reaches 0.1 at sqrt(0.2))
    # and hits b, stuck by friction (Ts = 2 > 0): friction is bounded, so the plastic impact
    # shares the momentum, both at sqrt(0.2)/2; then 2 w' = 1 - 0.5 (sliding friction 0.5)
    net = ds.Network("g").add(
        ds.Inertia(1.0, "a", name="Ja"), ds.Inertia(1.0, "b", name="Jb"), ds.Torque(1.0, "a"),
        ds.Gear(1, "a", "b", backlash=0.2, restitution=0, name="g"),
        ds.RotationalFriction(0.5, "b", Ts=2.0, name="fr"))
    ss = net.state_space()
    grid = [0.5, 1.0, 2.0, 3.0]
    res = ss.simulate(3.0, x0={n: 0.0 for n in ss.state_names}, t_eval=grid, rtol=1e-10,
                      atol=1e-12)
    t1 = math.sqrt(0.2)
    expected = [t1 / 2 + 0.25 * (g - t1) for g in grid]
    np.testing.assert_allclose(res["b_dot"], expected, atol=1e-9)


def test_a_held_integer_that_both_sides_push_back_onto_stops_named():
    # x' = 1/2 - floor(x) from 1.5: down to 1, where floor drops to 0 and pushes it back up:
    # a sliding motion on the edge, which a held integer cannot follow -- refused, named
    x = ds.coordinates("x")
    ss = ds.Newton([sp.Eq(x.diff(t), sp.Rational(1, 2) - sp.floor(x))], [x]).equations()\
        .state_space()
    with pytest.raises(ds.SimulationError, match=r"an edge of floor\(x\) at t = 1 "):
        ss.simulate(3.0, x0={"x": 1.5})

"""Simulink-style blocks in simulation: the play operator, the quantizer's held integer.

Each test checks the block against a closed form (tests/references/hybrid.py for the play
operator; the exact piecewise-constant integral for the quantizer).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

import dynsim as ds
from tests.references.hybrid import play_sine

t = ds.t
A, W, WIDTH = 1.0, 2.0, 0.5
GRID = np.linspace(0.0, 6.0, 601)


@pytest.mark.slow
def test_play_operator_on_a_sine_of_time_is_its_closed_form():
    # y = P_w[A sin(W t)]: engaged where sin(2t) = 0.25 (t = asin(0.25)/2), released at the
    # extrema; exact, since the input's rate is generated (no integration error in y)
    x = ds.coordinates("x")
    y = ds.backlash(A * sp.sin(W * t), WIDTH, name="play_t")
    ss = ds.StateSpace([-x + y], [x], outputs={"y": y})
    res = ss.simulate(6.0, x0={"x": 0.0}, t_eval=GRID, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["y"], play_sine(GRID, A, W, WIDTH, 0.0), atol=1e-12)
    first = res.switches[0]
    assert first.t == pytest.approx(np.arcsin(WIDTH / 2) / W, abs=1e-12)
    assert res.switches[1].t == pytest.approx(np.pi / (2 * W), abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_play_operator_on_a_state_follows_the_closed_form(method):
    # the input is a state x = sin(2 t) integrated from x' = 2 cos(2 t): y within the
    # state's own integration error of the closed form
    x, z = ds.coordinates("x z")
    y = ds.backlash(x, WIDTH, name="play_x")
    ss = ds.StateSpace([A * W * sp.cos(W * t), -z + y], [x, z], outputs={"y": y})
    res = ss.simulate(6.0, x0={"x": 0.0, "z": 0.0}, t_eval=GRID, method=method,
                      rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["y"], play_sine(GRID, A, W, WIDTH, 0.0), atol=1e-8)
    assert len(res.switches) == 8  # engage and release, four times in 6 s


@pytest.mark.slow
def test_play_operator_on_an_input_signal_follows_the_closed_form():
    u = ds.inputs("u")
    z = ds.coordinates("z")
    y = ds.backlash(u, WIDTH, name="play_u")
    ss = ds.StateSpace([-z + y], [z], inputs=[u], outputs={"y": y})
    res = ss.simulate(6.0, x0={"z": 0.0}, inputs={u: lambda tt: np.sin(W * tt)},
                      t_eval=GRID, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["y"], play_sine(GRID, A, W, WIDTH, 0.0), atol=1e-9)


def test_a_play_operator_width_is_checked_and_zero_width_is_the_identity():
    x = sp.Symbol("x")
    with pytest.raises(ds.ModelError, match="width = -1 is negative"):
        ds.backlash(x, -1)
    assert ds.backlash(x, 0) == x


@pytest.mark.slow
def test_quantized_sine_integrates_exactly():
    # x' = q round(sin t / q): piecewise constant, so x(6) is a sum of exact pieces; the
    # held integer switches exactly at sin t = (j + 1/2) q (no error from stepping over)
    q = 0.25
    x = ds.coordinates("x")
    ss = ds.StateSpace([ds.quantizer(sp.sin(t), q)], [x])
    res = ss.simulate(6.0, x0={"x": 0.0}, t_eval=[6.0], rtol=1e-12, atol=1e-14)

    def f(s):
        return q * np.floor(np.sin(s) / q + 0.5)

    edges = [0.0, 6.0]
    for j in range(-4, 4):
        a = np.arcsin((j + 0.5) * q)
        edges += [c for c in (a, np.pi - a, a + 2 * np.pi) if 0 < c < 6]
    edges = sorted(edges)
    exact = sum(quad(f, a, b, epsabs=1e-15)[0] for a, b in zip(edges[:-1], edges[1:]))
    assert res["x"][-1] == pytest.approx(exact, abs=1e-13)
    assert len(res.switches) == len(edges) - 2


@pytest.mark.slow
def test_mod_of_time_integrates_exactly():
    # x' = t mod 1: 5 full teeth of area 1/2 and half a tooth (area 1/8) by t = 5.5
    x = ds.coordinates("x")
    ss = ds.StateSpace([sp.Mod(t, 1)], [x])
    res = ss.simulate(5.5, x0={"x": 0.0}, t_eval=[5.5], rtol=1e-12, atol=1e-14)
    assert res["x"][-1] == pytest.approx(2.625, abs=1e-12)


def test_quantized_feedback_stops_where_the_quantizer_output_is_zero():
    # x' = -q round((x - 1)/q) from 0: the rate is q until (x - 1)/q + 1/2 reaches 0, at
    # x = 1 - q/2, where the output drops to 0 and the state holds there
    q = 0.25
    x = ds.coordinates("x")
    ss = ds.StateSpace([-ds.quantizer(x - 1, q)], [x])
    res = ss.simulate(6.0, x0={"x": 0.0}, rtol=1e-10, atol=1e-12)
    assert res["x"][-1] == pytest.approx(1 - q / 2, abs=1e-12)

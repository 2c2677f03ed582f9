"""A fractional power of |z| (a square-root damping law, the real cube root) stays defined
as z crosses zero: the compiled model keeps |z| there instead of the held (m z)**p, which is
NaN once the step that locates the crossing probes past it."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import dynsim as ds

t = ds.t


@pytest.mark.slow
@pytest.mark.parametrize("method", ["RK45", "DOP853", "auto"])
def test_square_root_damping_crosses_zero_velocity_like_scipy(method):
    x = ds.coordinates("x")
    m, k, c = ds.parameters("m k c")
    v = x.diff(t)
    law = -k * x - c * sp.sign(v) * sp.sqrt(sp.Abs(v))
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), law)], [x]).equations().state_space()
    r = ss.simulate(3, x0={x: 1.0, "x_dot": 0.0}, params={m: 1, k: 4, c: 0.1},
                    rtol=1e-10, atol=1e-12, t_eval=[3.0], method=method)
    ref = solve_ivp(lambda s, y: [y[1], -4 * y[0] - 0.1 * np.sign(y[1]) * np.sqrt(abs(y[1]))],
                    (0, 3), [1.0, 0.0], rtol=1e-12, atol=1e-14, method="DOP853")
    assert r["x"][-1] == pytest.approx(ref.y[0, -1], abs=1e-8)
    assert len(r.switches) >= 1  # the velocity reversal at t = pi/4 is located


def test_real_cube_root_spring_passes_through_zero():
    x = ds.coordinates("x")
    m, k = ds.parameters("m k")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * sp.real_root(x, 3))], [x]).equations()\
        .state_space()
    r = ss.simulate(3, x0={x: 1.0, "x_dot": 0.0}, params={m: 1, k: 4}, rtol=1e-12,
                    atol=1e-14, t_eval=[3.0])
    ref = solve_ivp(lambda s, y: [y[1], -4 * np.cbrt(y[0])], (0, 3), [1.0, 0.0],
                    rtol=1e-13, atol=1e-15, method="DOP853")
    assert r["x"][-1] == pytest.approx(ref.y[0, -1], abs=1e-9)

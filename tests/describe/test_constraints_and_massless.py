"""Constraints by Lagrange multipliers, and coordinates without inertia."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import same

t = ds.t


def test_cartesian_pendulum_rod_tension_from_multiplier():
    x, y = ds.coordinates("x y")
    m, g, l = ds.parameters("m g l")
    T = m * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    sysL = ds.Lagrangian(T, m * g * y, constraints=[x**2 + y**2 - l**2], coordinates=[x, y])
    eom = sysL.equations()
    (lam,) = eom.multipliers
    # Hand: m x'' = 2 lam x, m y'' = -m g + 2 lam y, and x x'' + y y'' + x'^2 + y'^2 = 0.
    v2 = x.diff(t) ** 2 + y.diff(t) ** 2
    expected = m * (g * y - v2) / (2 * (x**2 + y**2))
    assert same(eom.constraint_forces()[lam], expected)
    acc = eom.accelerations()
    assert same(acc[x.diff(t, 2)], 2 * expected * x / m)
    assert same(eom.equations[0].rhs, 2 * lam * x)


def test_cartesian_pendulum_state_space_asks_for_independent_coordinates():
    x, y = ds.coordinates("x y")
    m, g, l = ds.parameters("m g l")
    T = m * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    eom = ds.Lagrangian(T, m * g * y, constraints=[x**2 + y**2 - l**2]).equations()
    with pytest.raises(ds.ModelError, match="independent coordinates"):
        eom.state_space()


def test_meshed_gears_reduce_to_one_state_with_reflected_inertia():
    th1, th2 = ds.coordinates("theta1 theta2")
    J1, J2, N, B2 = ds.parameters("J1 J2 N B2")
    tau = ds.inputs("tau")
    T = J1 * th1.diff(t) ** 2 / 2 + J2 * th2.diff(t) ** 2 / 2
    sysL = ds.Lagrangian(T, D=B2 * th2.diff(t) ** 2 / 2, forces={th1: tau},
                         constraints=[th1 - N * th2])
    ss = sysL.equations().state_space(states=[th2, th2.diff(t)])
    assert ss.state_names == ["theta2", "theta2_dot"]
    # (J1 N^2 + J2) theta2'' = N tau - B2 theta2'
    assert same(ss.f[1], (N * tau - B2 * th2.diff(t)) / (J1 * N**2 + J2))
    assert ss.linearize().stability() == "marginal"
    # Left to choose, it keeps the first coordinate: (J1 + J2/N^2) theta1'' = tau - B2 theta1'/N^2
    ss1 = sysL.equations().state_space()
    assert ss1.state_names == ["theta1", "theta1_dot"]
    assert same(ss1.f[1], (tau - B2 * th1.diff(t) / N**2) / (J1 + J2 / N**2))


def test_massless_junction_between_spring_and_damper_is_first_order():
    x1, x2 = ds.coordinates("x1 x2")
    m, k, c = ds.parameters("m k c")
    F = ds.inputs("F")
    # mass x2 -- spring k -- junction x1 -- damper c -- ground
    sysL = ds.Lagrangian(m * x2.diff(t) ** 2 / 2, k * (x2 - x1) ** 2 / 2, c * x1.diff(t) ** 2 / 2,
                         forces={x2: F}, coordinates=[x1, x2])
    ss = sysL.equations().state_space()
    assert ss.state_names == ["x1", "x2", "x2_dot"]
    assert same(ss.f, sp.Matrix([k * (x2 - x1) / c, x2.diff(t), (F - k * (x2 - x1)) / m]))
    newton = ds.Newton([sp.Eq(c * x1.diff(t), k * (x2 - x1)),
                        sp.Eq(m * x2.diff(t, 2), F - k * (x2 - x1))], [x1, x2]).equations()
    assert newton.same_dynamics(sysL.equations())


def test_massless_lever_between_springs_is_eliminated():
    th, x = ds.coordinates("theta x")
    m, k1, k2, d1, d2 = ds.parameters("m k1 k2 d1 d2")
    V = k1 * (d1 * th) ** 2 / 2 + k2 * (x - d2 * th) ** 2 / 2
    ss = ds.Lagrangian(m * x.diff(t) ** 2 / 2, V).equations().state_space()
    assert ss.state_names == ["x", "x_dot"]
    k_eff = k1 * k2 * d1**2 / (k1 * d1**2 + k2 * d2**2)  # springs in series through the lever
    assert same(ss.f[1], -k_eff * x / m)


def test_coordinate_without_inertia_damping_or_stiffness_is_rejected():
    x, y = ds.coordinates("x y")
    m, k = ds.parameters("m k")
    with pytest.raises(ds.ModelError, match="coordinate y appears in none"):
        ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2, coordinates=[x, y])


@pytest.mark.slow
def test_cartesian_pendulum_simulates_with_multipliers_like_the_angle_model():
    import numpy as np

    x, y = ds.coordinates("x y")
    m, g, l = ds.parameters("m g l")
    eom = ds.Lagrangian(m * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2, m * g * y,
                        constraints=[x**2 + y**2 - l**2]).equations()
    (lam,) = eom.multipliers
    ss = eom.state_space(constraints="multipliers",
                         outputs={"phi": x**2 + y**2 - l**2,
                                  "tension": -2 * l * eom.constraint_forces()[lam]})
    vals = {m: 1.0, g: 9.81, l: 0.7}
    th0 = 1.0
    te = np.linspace(0, 3, 31)
    res = ss.simulate(3, x0={x: 0.7 * np.sin(th0), y: -0.7 * np.cos(th0), "x_dot": 0.0,
                             "y_dot": 0.0}, params=vals, t_eval=te, rtol=1e-11, atol=1e-12)
    th = ds.coordinates("theta")
    ang = ds.Lagrangian(m * l**2 * th.diff(t) ** 2 / 2, -m * g * l * sp.cos(th)).equations()\
        .state_space(outputs={"x": l * sp.sin(th), "y": -l * sp.cos(th)})
    ref = ang.simulate(3, x0={th: th0, "theta_dot": 0.0}, params=vals, t_eval=te,
                       rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(res["x"], ref["x"], atol=1e-7)
    np.testing.assert_allclose(res["y"], ref["y"], atol=1e-7)
    assert np.max(np.abs(res["phi"])) < 1e-8  # the rod length holds
    # rod tension from the multiplier: m (g cos(theta) + l theta'^2)
    w = ref["theta_dot"]
    np.testing.assert_allclose(res["tension"], 1.0 * (9.81 * np.cos(ref["theta"]) + 0.7 * w**2),
                               rtol=1e-6)

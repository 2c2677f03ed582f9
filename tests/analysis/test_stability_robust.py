"""Stability decided with tolerances from rounding, proved symbolically where it holds for
every positive parameter, and analyses that refuse NaN or singular inputs by name."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def test_a_slow_stable_mode_beside_a_fast_one_is_stable():
    # time constants 0.1 us and 1000 s: the slow eigenvalue -1e-3 is far above rounding
    x1, x2 = sp.symbols("x1 x2", real=True)
    lin = ds.StateSpace([-1e7 * x1, -1e-3 * x2], [x1, x2]).linearize()
    assert lin.stability() == "stable"
    assert ds.StateSpace([-1e-3 * x2], [x2]).linearize().stability() == "stable"


def test_a_tiny_growing_mode_beside_a_fast_decaying_one_is_unstable():
    x1, x2 = sp.symbols("x1 x2", real=True)
    assert ds.StateSpace([-1e7 * x1, 1e-3 * x2], [x1, x2]).linearize().stability() == "unstable"


def test_free_mass_drifts_but_two_free_integrators_stay_put():
    x, v = sp.symbols("x v", real=True)
    assert ds.StateSpace([v, 0 * v], [x, v]).linearize().stability() == "unstable"  # Jordan
    assert ds.StateSpace([0 * x, 0 * v], [x, v]).linearize().stability() == "marginal"


def servo():
    """Shaft angle theta, speed omega, armature current i: J w' = -B w + K_m i,
    L i' = v - R i - K_b w. Eigenvalues 0 and two with Re < 0 for all positive values."""
    th, w, i = sp.symbols("theta omega i", real=True)
    J, B, Km, Kb, L, R = ds.parameters("J B K_m K_b L R")
    v = ds.inputs("v")
    return ds.StateSpace([w, (-B * w + Km * i) / J, (v - R * i - Kb * w) / L], [th, w, i],
                         inputs=[v])


def test_the_dc_servo_is_marginal_for_every_positive_parameter():
    lin = servo().linearize()
    assert lin.parameters  # decided symbolically, not after substituting numbers
    assert lin.stability() == "marginal"
    num = lin.subs({"J": 0.01, "B": 0.1, "K_m": 0.05, "K_b": 0.05, "L": 0.5, "R": 1.0})
    assert num.stability() == "marginal"


def test_a_free_symbolic_mass_is_unstable():
    x, v = sp.symbols("x v", real=True)
    m = ds.parameters("m")
    F = ds.inputs("F")
    free_mass = ds.StateSpace([v, F / m], [x, v], inputs=[F]).linearize()
    assert free_mass.stability() == "unstable"  # double zero, one eigenvector: x = v0 t


def test_nan_entries_are_refused_by_name():
    x = sp.Symbol("x", real=True)
    k = ds.parameters("k")
    lin = ds.StateSpace([-k * x], [x]).linearize()
    for bad in (sp.nan, sp.oo):
        with pytest.raises(ds.ParameterError, match=r"parameter k = .* is not finite"):
            lin.subs({k: bad})
        bad_lin = replace(lin, A=sp.Matrix([[bad]]))  # a model built with such an entry
        for what in ("stability", "modes", "eigenvalues"):
            with pytest.raises(ds.ModelError, match=r"A\[0, 0\] = .* is not finite"):
                getattr(bad_lin, what)()


def oscillator(c):
    x = ds.coordinates("x")
    m, k = ds.parameters("m k")
    F = ds.inputs("F")
    L = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2, c * x.diff(t) ** 2 / 2, {x: F})
    return L.equations().state_space().linearize().subs({m: 1, k: 4})


def test_frequency_response_at_an_undamped_resonance_names_the_frequency():
    lin = oscillator(0)
    with pytest.raises(ds.ModelError, match=r"infinite at omega = 2 rad/s"):
        lin.frequency_response([1.0, 2.0])
    G = lin.frequency_response([1.0, 3.0], output="x")  # off resonance: 1/(k - m w^2)
    assert np.allclose(G, [1 / 3, -1 / 5])
    with pytest.raises(ds.ModelError, match="omega holds nan"):
        lin.frequency_response([np.nan])


def test_subs_accepts_a_parameter_that_only_shifts_the_output():
    x = sp.Symbol("x", real=True)
    k, y_off = ds.parameters("k y_off")
    u = ds.inputs("u")
    lin = ds.StateSpace([-k * x + u], [x], inputs=[u], outputs={"y": x + y_off}).linearize()
    num = lin.subs({k: 2, y_off: 1})
    assert num.y0 == {"y": 1}
    assert num.A == sp.Matrix([[-2]])
    with pytest.raises(ds.ParameterError, match="'mass'"):
        lin.subs({"mass": 1})


def test_to_control_renames_dotted_network_names_and_keeps_the_originals():
    pytest.importorskip("control")
    J, B = ds.parameters("J B")
    tau = ds.inputs("tau")
    net = ds.Network().add(ds.Inertia(J, "shaft"), ds.RotationalDamper(B, "shaft"),
                           ds.Torque(tau, "shaft"))
    ss = net.state_space(outputs=["shaft.v"], states=["shaft_dot"])
    sys = ss.linearize(params={J: 2.0, B: 1.0}).to_control()
    assert sys.output_labels == ["shaft_v"]
    assert sys.dynsim_labels == {"shaft_v": "shaft.v"}
    assert np.allclose(sys.poles(), [-0.5])


def test_a_nan_parameter_value_is_refused_by_name_before_linearizing():
    th = ds.coordinates("theta")
    m, c = ds.parameters("m c")
    ss = ds.Lagrangian(m * th.diff(t) ** 2 / 2, D=c * th.diff(t) ** 2 / 2).equations() \
        .state_space()
    with pytest.raises(ds.ParameterError, match=r"parameter c = nan is not finite"):
        ss.linearize(params={m: 1.0, c: float("nan")})
    with pytest.raises(ds.ParameterError, match=r"parameter m = inf is not finite"):
        ss.linearize(params={m: float("inf"), c: 1.0})

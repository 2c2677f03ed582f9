"""Every built-in example (every public function of dynsim.examples, found by introspection,
so that a new example cannot be left out) works with its defaults and its ``values``, is
simulated, and shows a physical fact: energy conserved by the conservative ones, a steady
state equal to its closed form, a converter's output averaging its textbook value."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dynsim as ds
from dynsim import examples
from tests.helpers import public_examples, switched_capacitor_stage

TIGHT = {"rtol": 1e-10, "atol": 1e-12}
PWM = 5e-5  # the converters' switching period (20 kHz)


def zeros(ss, **given) -> dict:
    return {**{n: 0.0 for n in ss.state_names}, **given}


def energy_drift(ex, x0: dict, t_end: float, **options) -> float:
    """max |E(t) - E(0)| / |E(0)| along a run, E = T + V of the example's Lagrangian."""
    eom = ex.model.equations()
    ss = eom.state_space(outputs={"E": ex.model.T + ex.model.V}, **options)
    res = ss.simulate(t_end, x0=zeros(ss, **x0), params=ex.values,
                      t_eval=np.linspace(0, t_end, 201), **TIGHT)
    assert res.status == "ok"
    return float(np.max(np.abs(res["E"] - res["E"][0])) / abs(res["E"][0]))


def final(ex, ss, x0: dict, inputs: dict, t_end: float, params=None, **options):
    res = ss.simulate(t_end, x0=zeros(ss, **x0), params={**ex.values, **(params or {})},
                      inputs=inputs, **options)
    assert res.status == "ok"
    return {n: float(res[n][-1]) for n in res.state_names}, res


# -- one check per example ----------------------------------------------------------------
def check_pendulum(ex):
    """A constant torque tau holds the damped pendulum at sin(theta) = tau / (m g l)."""
    ss = ex.model.equations().state_space()
    end, _ = final(ex, ss, {"theta": 0.3}, {ex.tau: 0.5}, 60.0, **TIGHT)
    v = ex.values
    assert end["theta"] == pytest.approx(math.asin(0.5 / (v[ex.m] * v[ex.g] * v[ex.l])),
                                         abs=1e-8)
    assert abs(end["theta_dot"]) < 1e-8


def check_symmetric_top(ex):
    """The heavy top (no friction) keeps its energy."""
    assert energy_drift(ex, {"theta": 0.5, "psi_dot": 2.0, "phi_dot": 150.0}, 0.5) < 1e-8


def check_gimbal(ex):
    """With no motor torque the gimballed gyroscope keeps its energy."""
    assert energy_drift(ex, {"b": 0.3, "a_dot": 0.5, "c_dot": 50.0}, 0.5) < 1e-8


def check_rolling_disc(ex):
    """Rolling without slipping does no work: the disc keeps its energy."""
    drift = energy_drift(ex, {"q2": 0.2, "q1_dot": 1.0, "q3_dot": -20.0}, 0.5,
                         multipliers=False)
    assert drift < 1e-8


def check_cart_chain_3d(ex):
    """The free cart with its spatial chain keeps its energy."""
    assert energy_drift(ex, {"a": 0.4, "b": 0.3, "c": -0.2, "x_dot": 0.5}, 1.0) < 1e-8


def check_kepler(ex):
    """H = E = -1/2 along the orbit, and after one period 2 pi it is back at the pericenter."""
    res = ex.model.simulate(ex.period, x0=ex.x0, t_eval=np.linspace(0, ex.period, 201),
                            **TIGHT)
    assert res.status == "ok"
    assert np.max(np.abs(ex.energy(res) - ex.E)) < 1e-9
    for name in ("x", "y", "p_x", "p_y"):
        assert res[name][-1] == pytest.approx(ex.x0[ds.coordinates(name)], abs=1e-7)


def motor_speed(v, u, L, R, f, Km, Kb) -> float:
    """Steady speed of the armature-controlled motor: w = K_m u / (R f + K_m K_b)."""
    return v[Km] * u / (v[R] * v[f] + v[Km] * v[Kb])


def check_dc_motor(ex):
    """At a constant voltage the motor turns at w = K_m u / (R f + K_m K_b), drawing the
    current f w / K_m."""
    ss = ex.model.equations().state_space()
    end, _ = final(ex, ss, {}, {ex.u: 1.0}, 3.0, **TIGHT)
    w = motor_speed(ex.values, 1.0, ex.L, ex.R, ex.f, ex.K_m, ex.K_b)
    assert end["theta_dot"] == pytest.approx(w, rel=1e-8)
    assert end["q_dot"] == pytest.approx(ex.values[ex.f] * w / ex.values[ex.K_m], rel=1e-8)


def check_dc_motor_current_speed(ex):
    """The stiff motor written in (i, w) reaches the same steady speed and current."""
    end, _ = final(ex, ex.model, {}, {ex.u: 1.0}, 40.0, **TIGHT)
    w = motor_speed(ex.values, 1.0, ex.L, ex.R, ex.f, ex.K_m, ex.K_b)
    assert end["w"] == pytest.approx(w, rel=1e-8)
    assert end["i"] == pytest.approx(ex.values[ex.f] * w / ex.values[ex.K_m], rel=1e-8)


def check_n_link_pendulum(ex):
    """The undamped double pendulum keeps its energy (its T and V are the example's)."""
    assert energy_drift(ex, {"q0": 0.5, "q1": -0.3}, 2.0) < 1e-8


def check_mass_chain(ex):
    """Pushed by a constant F, mass i of the chain settles at i F / k (each spring carries
    F); c is raised to 20 so that it settles within the run."""
    ss = ex.net.state_space()
    end, _ = final(ex, ss, {}, {ex.F: 2.0}, 12.0, params={ex.c: 20.0}, **TIGHT)
    k = ex.values[ex.k]
    for i in (1, 2):
        assert end[f"x{i}"] == pytest.approx(i * 2.0 / k, rel=1e-8)


def check_star_network(ex):
    """Pushed by F, the hub settles at X with F = sum_i k k_i / (k + k_i) X, spoke i at
    k X / (k + k_i), k_i = k (1 + i/n) its ground spring."""
    ss = ex.net.state_space()
    end, _ = final(ex, ss, {}, {ex.F: 1.0}, 0.5, **TIGHT)
    k, n = ex.values[ex.k], 3
    ki = [k * (1 + i / n) for i in range(1, n + 1)]
    X = 1.0 / sum(k * g / (k + g) for g in ki)
    assert end["hub"] == pytest.approx(X, rel=1e-7)
    for i, g in enumerate(ki, 1):
        assert end[f"x{i}"] == pytest.approx(k * X / (k + g), rel=1e-7)


def check_position_servo(ex):
    """Under a constant torque: theta = (tau/b) (t - tau_m (1 - exp(-t/tau_m))), tau_m =
    J/b (the closed form of J theta'' + b theta' = tau from rest)."""
    end, _ = final(ex, ex.ss, {}, {ex.tau: 0.2}, 1.0, **TIGHT)
    J, b = ex.values[ex.J], ex.values[ex.b]
    tm = J / b
    assert end["theta"] == pytest.approx(0.2 / b * (1.0 - tm * (1 - math.exp(-1.0 / tm))),
                                         rel=1e-8)
    assert end["theta_dot"] == pytest.approx(0.2 / b * (1 - math.exp(-1.0 / tm)), rel=1e-8)


def check_rc_ladder(ex):
    """A constant source charges every capacitor of the ladder to its voltage."""
    ss = ex.net.state_space()
    end, _ = final(ex, ss, {}, {ex.u: 1.0}, 0.2, **TIGHT)
    assert all(v == pytest.approx(1.0, abs=1e-9) for v in end.values())


def converter_average(ex, duty: float, x0: dict, expected: float) -> None:
    """From the ideal converter's average operating point, the capacitor voltage averaged
    over the last of 80 switching periods is the textbook value within its ripple (or 1 %)."""
    t_end = 80 * PWM
    te = np.linspace(t_end - PWM, t_end, 401)
    ss = ex.net.state_space()
    _, res = final(ex, ss, x0, {ex.s: ds.signals.pulse(1.0, period=PWM, duty=duty)}, t_end,
                   t_eval=te)
    mean = np.trapezoid(res["C.v"], te) / PWM
    assert abs(mean - expected) <= max(np.ptp(res["C.v"]), 0.01 * abs(expected))


def check_boost(ex):
    """The boost converter averages V_in / (1 - D)."""
    converter_average(ex, 0.5, {"L.i": 4.8, "C.v": 24.0}, 12.0 / 0.5)


def check_buck(ex):
    """The buck converter averages D V_in."""
    converter_average(ex, 0.4, {"L.i": 0.48, "C.v": 4.8}, 0.4 * 12.0)


def check_buck_boost(ex):
    """The inverting buck-boost averages -D / (1 - D) V_in."""
    converter_average(ex, 0.6, {"L.i": 4.5, "C.v": -18.0}, -0.6 / 0.4 * 12.0)


def check_half_wave_rectifier(ex):
    """Fed a 10 V, 50 Hz sine, the ideal diode charges the capacitor to the peak, 10 V."""
    ss = ex.net.state_space()
    _, res = final(ex, ss, {}, {ex.s: ds.signals.sine(10.0, frequency=50.0)}, 0.1)
    assert res.refined(4000)["C.v"].max() == pytest.approx(10.0, abs=5e-3)


def check_switched_capacitor(ex):
    """C2 at each clock period's end is the stage's exact recurrence (charge shared at every
    closing of S2), to the run's tolerance."""
    ss = ex.net.state_space()
    s1, s2 = ex.s
    T, n = 1e-3, 12
    val = {p.name: v for p, v in ex.values.items()}
    _, res = final(ex, ss, {}, {s1: ds.signals.pulse(1.0, period=T, duty=0.4),
                                s2: ds.signals.pulse(1.0, period=T, duty=0.4, at=T / 2)},
                   n * T, t_eval=[k * T for k in range(1, n + 1)], **TIGHT)
    exact = switched_capacitor_stage(val["V_in"], val["C1"], val["C2"], val["R"], T, n)
    assert np.max(np.abs(np.asarray(res["C2.v"]) - exact)) <= 1e-8 * val["V_in"]
    assert len(res.events) == 2 * n  # each closing listed


CHECKS = {name[len("check_"):]: fn for name, fn in globals().copy().items()
          if name.startswith("check_")}



def test_every_example_has_a_check_and_every_check_an_example():
    """A new example without a simulated check (or a check of a removed one) fails here."""
    assert sorted(CHECKS) == public_examples()


@pytest.mark.parametrize("name", public_examples())
def test_the_example_with_its_defaults_simulates_and_shows_its_physical_fact(name):
    ex = getattr(examples, name)()
    assert isinstance(ex.values, dict)
    CHECKS[name](ex)

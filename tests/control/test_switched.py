"""Switched models per mode and state-space averaging: the ideal boost converter.

The boost's closed-switch and open-switch equations (inductor current i, capacitor voltage
v, load R): closed L i' = Vin, C v' = -v/R; open L i' = Vin - v, C v' = i - v/R. The
averaged model's operating point and control-to-output transfer function are the standard
results (Erickson and Maksimovic, Fundamentals of Power Electronics, ch. 7-8), written out
by hand below.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

iL, vC = ds.coordinates("i_L v_C")
L, C, R, Vin = ds.parameters("L C R V_in")
s_, d_ = ds.inputs("s d")
D = sp.Symbol("D", positive=True)


def boost():
    on = ds.StateSpace([Vin / L, -vC / (R * C)], [iL, vC])
    off = ds.StateSpace([(Vin - vC) / L, (iL - vC / R) / C], [iL, vC])
    return ds.Switched({"closed": on, "open": off}, by=s_, outputs={"v": vC})


def test_a_switched_model_is_each_modes_law_for_its_switch_value():
    m = boost()
    assert sp.simplify(m.f[0].subs(s_, 1) - Vin / L) == 0
    assert sp.simplify(m.f[1].subs(s_, 0) - (iL - vC / R) / C) == 0


def test_the_averaged_boost_has_the_operating_point_vin_over_one_minus_d():
    avg = ds.average(boost(), s_, d_, outputs={"v": vC})
    eq = avg.equilibria(inputs={d_: D})
    assert len(eq) == 1
    (point,) = eq
    assert sp.simplify(point[vC] - Vin / (1 - D)) == 0
    assert sp.simplify(point[iL] - Vin / (R * (1 - D) ** 2)) == 0


def test_the_control_to_output_transfer_function_has_the_right_half_plane_zero():
    avg = ds.average(boost(), s_, d_, outputs={"v": vC})
    V = Vin / (1 - D)
    lin = avg.linearize(x0={iL: V / (R * (1 - D)), vC: V}, u0={d_: D})
    G = sp.simplify(lin.transfer_function(input=d_, output="v"))
    s = ds.s
    by_hand = (V / (1 - D)) * (1 - s * L / (R * (1 - D) ** 2)) / (
        L * C / (1 - D) ** 2 * s**2 + L / (R * (1 - D) ** 2) * s + 1)
    assert sp.simplify(G - by_hand) == 0
    # DC gain Vin/(1 - D)^2 and the zero at R (1 - D)^2 / L, in the right half plane
    assert sp.simplify(G.subs(s, 0) - Vin / (1 - D) ** 2) == 0
    num = sp.numer(sp.together(G))
    assert sp.simplify(num.subs(s, R * (1 - D) ** 2 / L)) == 0


def test_the_switched_boost_in_steady_state_averages_to_vin_over_one_minus_d():
    # Vin = 12 V, D = 0.5, 20 kHz, L = 1 mH, C = 100 uF, R = 10 Ohm: continuous conduction
    # (K = 2L/(R T) = 4 > D (1 - D)^2); the average of v over a period is Vin/(1 - D) = 24 V
    # within the ripple V D T/(R C) = 0.6 V
    T, Dv = 5e-5, 0.5
    vals = {L: 1e-3, C: 1e-4, R: 10.0, Vin: 12.0}
    m = boost()
    grid = np.linspace(0, T, 401)
    pss = m.periodic_steady_state(T, guess={"i_L": 4.8, "v_C": 24.0}, params=vals,
                                  inputs={s_: ds.signals.pulse(1.0, period=T, duty=Dv)},
                                  t_eval=grid)
    v = pss.trajectory["v_C"]
    mean = np.trapezoid(v, grid) / T
    ripple = 24.0 * Dv * T / (10.0 * 1e-4)
    assert abs(mean - 24.0) <= ripple
    assert np.ptp(v) == pytest.approx(ripple, rel=0.05)  # the capacitor discharges at v/R
    assert pss.stable is True


def test_averaging_refuses_a_model_not_affine_in_the_switch():
    x = ds.coordinates("x")
    m = ds.StateSpace([-x + s_**2], [x], [s_])
    with pytest.raises(ds.ModelError, match="not affine in the switching function s"):
        ds.average(m, s_, 0.5)


def test_switched_modes_must_share_their_states():
    x, y = ds.coordinates("x y")
    with pytest.raises(ds.ModelError, match="has states x but mode 'b' has y"):
        ds.Switched({"a": ds.StateSpace([-x], [x]), "b": ds.StateSpace([-y], [y])}, by=s_)


@pytest.mark.slow
def test_the_boost_in_discontinuous_conduction_matches_the_closed_form_gain():
    # the diode written into the open mode: it conducts while i > 0 and blocks at i = 0
    # (i held there while Vin < v: the edge of a Filippov sliding motion); with
    # K = 2L/(R T) = 0.08 < D (1 - D)^2 the inductor current returns to 0 each period and
    # the gain is M = (1 + sqrt(1 + 4 D^2 / K))/2 (Erickson and Maksimovic, ch. 5)
    import math

    on = ds.StateSpace([Vin / L, -vC / (R * C)], [iL, vC])
    off = ds.StateSpace([sp.Piecewise(((Vin - vC) / L, iL > 0),
                                      (sp.Max((Vin - vC) / L, 0), True)),
                         (iL - vC / R) / C], [iL, vC])
    m = ds.Switched({"closed": on, "open": off}, by=s_)
    T, Dv = 5e-5, 0.3
    vals = {L: 20e-6, C: 1e-3, R: 10.0, Vin: 12.0}
    K = 2 * 20e-6 / (10.0 * T)
    M = (1 + math.sqrt(1 + 4 * Dv**2 / K)) / 2
    grid = np.linspace(0, T, 801)
    pss = m.periodic_steady_state(T, guess={"i_L": 0.0, "v_C": 12.0 * M}, params=vals,
                                  inputs={s_: ds.signals.pulse(1.0, period=T, duty=Dv)},
                                  t_eval=grid)
    gain = np.trapezoid(pss.trajectory["v_C"], grid) / T / 12.0
    assert gain == pytest.approx(M, rel=0.01)  # the target: 1 %
    assert pss.trajectory["i_L"].min() == 0.0   # the diode blocks: never negative

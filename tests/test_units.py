"""The dimension check (dynsim.units): every term of every derived equation has one
dimension; the handbook's printed double-pendulum torque equations fail it, named by term
and coordinate, and their corrected form passes."""

from __future__ import annotations

from pathlib import Path

import sympy as sp

import dynsim as ds
from dynsim.units import dimension, unit

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
UNITS = {"m1": "kg", "m2": "kg", "l1": "m", "l2": "m", "g": "m/s**2", "theta1": "rad",
         "theta2": "rad", "T1": "N*m", "T2": "N*m"}


def double_pendulum(rhs1, rhs2):
    """Handbook example 2.3.10 with joint torques, as printed (rhs T1, T2) or corrected."""
    t = ds.t
    th1, th2 = ds.coordinates("theta1 theta2")
    m1, m2, l1, l2, g = ds.parameters("m1 m2 l1 l2 g")
    T1, T2 = ds.inputs("T1 T2")
    d1, d2 = th1.diff(t), th2.diff(t)
    eq1 = sp.Eq((m1 + m2) * l1 * th1.diff(t, 2) + m2 * l2 * sp.cos(th1 - th2) * th2.diff(t, 2)
                + m2 * l2 * sp.sin(th1 - th2) * d2**2 + (m1 + m2) * g * sp.sin(th1),
                rhs1(T1, l1))
    eq2 = sp.Eq(l2 * th2.diff(t, 2) + l1 * sp.cos(th1 - th2) * th1.diff(t, 2)
                - l1 * sp.sin(th1 - th2) * d1**2 + g * sp.sin(th2), rhs2(T2, m2, l2))
    return ds.Newton([eq1, eq2], [th1, th2]).equations()


def test_the_printed_double_pendulum_torque_equations_fail_and_name_the_torques():
    eom = double_pendulum(lambda T1, l1: T1, lambda T2, m2, l2: T2)
    report = eom.check_units(UNITS)
    assert not report
    assert len(report.problems) == 2
    assert report.problems[0].startswith("the equation of theta1: the term T1 is")
    assert report.problems[1].startswith("the equation of theta2: the term T2 is")


def test_the_corrected_equations_pass():
    eom = double_pendulum(lambda T1, l1: T1 / l1, lambda T2, m2, l2: T2 / (m2 * l2))
    report = eom.check_units(UNITS)
    assert report, str(report)
    assert str(report) == "units: every term of every equation agrees"


def test_a_derived_pendulum_is_consistent_and_a_function_of_a_length_is_not():
    model = ds.load(EXAMPLES / "pendulum.toml")
    assert model.check_units()
    th = ds.coordinates("theta")
    l, g = ds.parameters("l g")
    eom = ds.Newton([sp.Eq(th.diff(ds.t, 2), -g / l * sp.sin(l))], [th]).equations()
    report = eom.check_units({"l": "m", "g": "m/s**2", "theta": "rad"})
    assert not report and "argument of sin" in report.problems[0]


def test_units_are_read_by_the_whitelist_and_have_si_dimensions():
    from sympy.physics.units import length, mass, time

    assert dimension(unit("N*m")) == dimension(unit("J"))
    dims = dimension(unit("kg*m/s**2"))
    assert {str(k): v for k, v in dims.items()} == {str(mass): 1, str(length): 1,
                                                      str(time): -2}
    try:
        unit("__import__('os')")
    except ds.ModelError as exc:
        assert "not allowed" in str(exc)
    else:
        raise AssertionError("a hostile unit was accepted")


def test_simulation_takes_values_with_units_in_si():
    """10 degrees and J = 10 g m^2 are the run from pi/18 rad and J = 0.01 kg m^2."""
    import numpy as np
    from sympy.physics import units as u

    from dynsim import examples
    from dynsim.units import si_magnitude

    assert si_magnitude(50 * u.cm) == 0.5
    assert np.isclose(si_magnitude(3 * u.km / u.hour), 3000 / 3600)
    ex = examples.position_servo()
    opts = dict(inputs={ex.tau: 0.05}, t_eval=[0.5, 1.0])
    a = ex.ss.simulate(1.0, x0={"theta": 10 * u.degree, "theta_dot": 0},
                       params={ex.J: 10 * u.g * u.m**2, ex.b: 0.1}, **opts)
    b = ex.ss.simulate(1.0, x0={"theta": float(sp.pi / 18), "theta_dot": 0},
                       params={ex.J: 0.01, ex.b: 0.1}, **opts)
    np.testing.assert_array_equal(a.states, b.states)

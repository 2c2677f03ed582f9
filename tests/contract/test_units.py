"""The dimension check (dynsim.contract.units): every term of every derived equation has one
dimension; the handbook's printed double-pendulum torque equations fail it, named by term
and coordinate, and their corrected form passes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from sympy.physics import units as u

import dynsim as ds
from dynsim.contract.units import dimension, unit
from dynsim.core.errors import ModelError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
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
    from dynsim.contract.units import si_magnitude

    assert si_magnitude(50 * u.cm) == 0.5
    assert np.isclose(si_magnitude(3 * u.km / u.hour), 3000 / 3600)
    ex = examples.position_servo()
    opts = dict(inputs={ex.tau: 0.05}, t_eval=[0.5, 1.0])
    a = ex.ss.simulate(1.0, x0={"theta": 10 * u.degree, "theta_dot": 0},
                       params={ex.J: 10 * u.g * u.m**2, ex.b: 0.1}, **opts)
    b = ex.ss.simulate(1.0, x0={"theta": float(sp.pi / 18), "theta_dot": 0},
                       params={ex.J: 0.01, ex.b: 0.1}, **opts)
    np.testing.assert_array_equal(a.states, b.states)


# ------------------------------------------------- units declared on a Python model --
def _declared_pendulum():
    import dynsim as ds
    th = ds.coordinates("theta")
    m, l, g, c = ds.parameters("m l g c")
    tau = ds.inputs("tau")
    w = th.diff(ds.t)
    L = ds.Lagrangian(T=m * l**2 * w**2 / 2, V=-m * g * l * sp.cos(th), D=c * w**2 / 2,
                      forces={th: tau})
    # the rod's tension m l w^2 + m g cos(theta): a force
    ss = L.equations().state_space(outputs=["theta", m * l * w**2 + m * g * sp.cos(th)])
    units = {th: "rad", m: "kg", l: "m", g: "m/s**2", c: "N*m*s", tau: "N*m"}
    return ss.with_units(units), th, (m, l, g, c), tau


def test_declared_units_reach_states_velocities_inputs_and_derived_outputs():
    """A coordinate's velocity is per second; an output's unit is its expression's
    dimension (the tension m l theta'^2 + m g cos(theta) is a force, N)."""
    ss, th, _, tau = _declared_pendulum()
    labels = ss.signal_units()
    assert labels["theta"] == "rad" and labels["theta_dot"] == "(rad)/s"
    assert labels["tau"] == "N*m"
    tension = [n for n in ss.output_names if n != "theta"][0]
    assert labels[tension] == "N"


def test_values_with_units_are_converted_and_a_wrong_dimension_is_refused():
    """10 degrees and 10 g give the run of pi/18 and 0.01 kg; 10 cm for an angle is an
    error naming the state and its declared unit."""
    ss, th, (m, l, g, c), tau = _declared_pendulum()
    plain = ss.simulate(1.0, x0={th: math.pi / 18, "theta_dot": 0}, inputs={tau: 0},
                        params={m: 0.01, l: 0.5, g: 9.81, c: 1e-4})
    given = ss.simulate(1.0, x0={th: 10 * u.deg, "theta_dot": 0}, inputs={tau: 0},
                        params={m: 10 * u.g, l: 50 * u.cm, g: 9.81, c: 1e-4})
    np.testing.assert_array_equal(plain.states, given.states)
    assert given.units["theta_dot"] == "(rad)/s"
    with pytest.raises(ModelError, match=r"x0 of theta is 10\*centimeter.*declared in rad"):
        ss.simulate(1.0, x0={th: 10 * u.cm, "theta_dot": 0}, inputs={tau: 0},
                    params={m: 0.01, l: 0.5, g: 9.81, c: 1e-4})
    with pytest.raises(ModelError, match=r"params of l is .*second.*declared in m"):
        ss.simulate(1.0, x0={th: 0.1, "theta_dot": 0}, inputs={tau: 0},
                    params={m: 0.01, l: 2 * u.s, g: 9.81, c: 1e-4})


def test_units_for_unknown_names_or_unreadable_units_are_refused_by_name():
    ss, *_ = _declared_pendulum()
    with pytest.raises(ModelError, match="'mass', which is not a parameter"):
        ss.with_units({"mass": "kg"})
    with pytest.raises(ModelError, match="the unit of m, 'kgg', cannot be read"):
        ss.with_units({"m": "kgg"})


def test_a_dimension_is_shown_in_a_named_unit_when_one_matches():
    from dynsim.contract.units import unit_text
    assert unit_text(dimension(unit("kg*m**2/s**2"))) == "N*m"
    assert unit_text(dimension(unit("J/s"))) == "W"
    assert unit_text(dimension(unit("m**3/s"))) == "m**3/s"
    assert unit_text({}) == ""


@pytest.mark.parametrize("text", ["furlong", "furlong/s**2", "kg*furlong"])
def test_an_unknown_unit_is_named_as_a_unit_with_the_units_there_are(text):
    """UN03: check_units with 'furlong' said 'furlong is not declared ... (declare it under
    [parameters])', the expression parser's hint; now it is an unknown unit, with the list."""
    x = ds.coordinates("x")
    m, k = ds.parameters("m k")
    eom = ds.Lagrangian(m * x.diff(ds.t) ** 2 / 2, k * x**2 / 2).equations()
    with pytest.raises(ModelError, match=r"unknown unit furlong \(in '.*'\); the units are "
                                         r"A, bar, C, .*kg.*, combined with"):
        eom.check_units({x: text, m: "kg", k: "N/m"})

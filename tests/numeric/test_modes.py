"""Non-smooth functions as modes: in the mass matrix as in the right-hand side, and the
start on a switching surface decided by the model's own value there (inclusive or strict
conditions, Heaviside's value at 0), as Filippov and Modelica decide it; a state resting
on a surface switches as soon as it leaves. Expected values are closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.numeric import codegen
from tests.helpers import METHODS

t = ds.t


@pytest.mark.parametrize("method", METHODS)
def test_sign_in_the_mass_matrix_switches_at_its_surface(method):
    # (2 + sign q) q'' = -q from q = 1 at rest: q = cos(t/sqrt 3) until q = 0 at
    # T1 = pi sqrt(3)/2, where q' = -1/sqrt 3; then q'' = -q, q = -sin(t - T1)/sqrt 3 until
    # T1 + pi > 5. One switch at T1; the value at 5 to integration accuracy (it was off by
    # 2e-9 with no switch: sign(q) was integrated across its jump).
    q = ds.coordinates("q")
    ss = ds.Newton([sp.Eq((2 + sp.sign(q)) * q.diff(t, 2), -q)], [q]).equations()\
        .state_space()
    res = ss.simulate(5.0, x0={q: 1.0, q.diff(t): 0.0}, rtol=1e-10, atol=1e-12, t_eval=[5.0],
                      method=method)
    t1 = np.pi * np.sqrt(3) / 2
    assert len(res.switches) == 1
    assert res.switches[0].t == pytest.approx(t1, abs=1e-8)
    assert res["q"][-1] == pytest.approx(-np.sin(5.0 - t1) / np.sqrt(3), abs=1e-9)
    assert res["q"][-1] == pytest.approx(-0.43840270685143, abs=1e-9)


CASES = [
    # (law, its value at x = 0, so the flow from 0 and x(0.5))
    (lambda x: sp.Piecewise((1, x >= 0), (-1, True)), 0.5),
    (lambda x: sp.Piecewise((1, x > 0), (-1, True)), -0.5),
    (lambda x: sp.Piecewise((-1, x <= 0), (1, True)), -0.5),
    (lambda x: sp.Piecewise((-1, x < 0), (1, True)), 0.5),
    (lambda x: 2 * sp.Heaviside(x, 1) - 1, 0.5),
    (lambda x: 2 * sp.Heaviside(x, 0) - 1, -0.5),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("law, expected", CASES)
def test_start_on_a_repelling_surface_follows_the_value_there(law, expected, method):
    # x' = +1 for x > 0, -1 for x < 0 (both sides leave x = 0): the value the law itself
    # gives at x = 0 (the branch whose condition holds there, inclusivity included, or
    # Heaviside's second argument) points into one side, whose law then holds: x = +-t.
    x = sp.Symbol("x", real=True)
    res = ds.StateSpace([law(x)], [x]).simulate(0.5, x0={x: 0.0}, t_eval=[0.5],
                                                method=method)
    assert res["x"][-1] == pytest.approx(expected, abs=1e-12)


def test_inclusive_and_strict_conditions_compile_to_different_code():
    # x >= 0 and x > 0 differ on the surface: the generated source (and so the compile
    # cache key, a hash of it) must differ, or one model runs the other's library.
    x = sp.Symbol("x", real=True)
    inclusive = ds.StateSpace([sp.Piecewise((1, x >= 0), (-1, True))], [x])
    strict = ds.StateSpace([sp.Piecewise((1, x > 0), (-1, True))], [x])
    assert codegen.generate(inclusive).source != codegen.generate(strict).source


@pytest.mark.parametrize("method", METHODS)
def test_rate_zero_on_a_repelling_surface_stays_there(method):
    # x' = sign(x) at x = 0 is 0 (sign(0) = 0): x = 0 is a solution of the model as
    # written, and the run keeps it rather than pick a side.
    x = sp.Symbol("x", real=True)
    res = ds.StateSpace([sp.sign(x)], [x]).simulate(1.0, x0={x: 0.0}, method=method)
    assert np.all(res["x"] == 0.0)


@pytest.mark.parametrize("method", METHODS)
def test_state_leaving_a_surface_it_rested_on_switches_its_mode(method):
    # x' = sign(x) + t from x = 0: the rate is 0 at t = 0 and t > 0 after, so x leaves to
    # x > 0 at once and then x' = 1 + t: x(1) = 1 + 1/2. (Holding sign = 0 gave 1/2.)
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([sp.sign(x) + u], [x], inputs=[u])
    res = ss.simulate(1.0, x0={x: 0.0}, inputs={u: ds.signals.ramp(1.0)}, t_eval=[1.0],
                      method=method, rtol=1e-10, atol=1e-12)
    assert res["x"][-1] == pytest.approx(1.5, abs=1e-8)
    assert len(res.switches) == 1 and res.switches[0].t < 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_block_at_rest_under_a_growing_push_sticks_until_the_push_reaches_the_friction(method):
    # m x'' = F - k sign(x') with F = t from rest: Coulomb friction holds the block (a
    # Filippov sliding mode on x' = 0, the friction force equal to the push) until F = k at
    # t = 0.5, then a = (t - 0.5)/m: x'(1) = 0.5^2/2 = 0.125, x(1) = 0.5^3/6. Held modes
    # integrated it frictionless (x'(1) = 0.5); then the run stopped as sticking.
    x = ds.coordinates("x")
    m, k = ds.parameters("m k_Fc")
    force = ds.inputs("F")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), force - k * sp.sign(x.diff(t)))], [x])\
        .equations().state_space()
    res = ss.simulate(1.0, x0={x: 0.0, "x_dot": 0.0}, inputs={force: ds.signals.ramp(1.0)},
                      params={m: 1, k: 0.5}, method=method, rtol=1e-10, atol=1e-12)
    assert res.status == "ok"
    assert res["x_dot"][-1] == pytest.approx(0.125, abs=1e-8)
    assert res["x"][-1] == pytest.approx(0.5**3 / 6, abs=1e-8)
    stuck = res.t < 0.5 - 1e-9
    assert np.all(np.abs(res["x"][stuck]) <= 1e-15)  # held, not creeping
    leave = [e for e in res.events if e.name.startswith("leave")]
    assert len(leave) == 1 and leave[0].t == pytest.approx(0.5, abs=1e-9)


def test_outputs_are_the_functions_as_written_at_each_point():
    # outputs are not integrated: sign(q) in an output is evaluated at each reported
    # point, -1 where q < 0 and +1 where q > 0 (q = cos t: negative on (pi/2, 3 pi/2))
    q = ds.coordinates("q")
    ss = ds.Newton([q.diff(t, 2) + q], [q]).equations()\
        .state_space(outputs={"s": sp.sign(q)})
    times = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    res = ss.simulate(5.0, x0={q: 1.0, q.diff(t): 0.0}, t_eval=times)
    np.testing.assert_array_equal(res["s"], np.sign(np.cos(times)))

"""Review findings on linear models: exact stability, DC gain beside a free mode, and the
parameters' declared assumptions enforced by every analysis, not only by simulate."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t
R = sp.Rational


def linear(A):
    """The linear model z' = A z (states z0, z1, ...) about z = 0."""
    A = sp.Matrix(A)
    zs = sp.symbols(f"z0:{A.rows}", real=True)
    ss = ds.StateSpace(list(A * sp.Matrix(zs)), list(zs))
    return ss.linearize(x0={z: 0 for z in zs})


# -- 1. stability decided exactly from exact entries ---------------------------------------
def test_slow_linear_growth_beside_a_fast_mode_is_unstable():
    # z1' = 1e-6 z2, z2' = 0: z1 = z1(0) + 1e-6 z2(0) t grows without bound. The block
    # N = [[0, 1e-6], [0, 0]] is nilpotent and nonzero, so exp(N t) = I + N t (reference).
    A = sp.Matrix([[-10**7, 0, 0], [0, 0, R(1, 10**6)], [0, 0, 0]])
    N = A[1:, 1:]
    assert (N**2).is_zero_matrix and not N.is_zero_matrix
    lin = linear(A)
    assert lin.A == A  # linearize keeps exact entries exact
    assert lin.stability() == "unstable"
    # the same matrix in floats: the Jordan rank is judged in its own row, not against 1e7
    assert linear(A.evalf()).stability() == "unstable"


@pytest.mark.parametrize("exact", [True, False])
def test_a_tiny_growth_rate_beside_a_fast_decay_is_unstable(exact):
    # diagonal: the eigenvalues are the entries, and +1e-9 > 0 is a growing mode
    A = sp.diag(R(1, 10**9), -10**7) if exact else sp.diag(sp.Float(1e-9), sp.Float(-1e7))
    assert linear(A).stability() == "unstable"


@pytest.mark.parametrize("sign, expected", [(-1, "stable"), (1, "unstable")])
def test_a_rate_below_double_precision_keeps_its_sign(sign, expected):
    # z' = -k z with k = 10**-400 decays (eigenvalue -k < 0): as a double k would be 0
    z = sp.Symbol("z", real=True)
    k = ds.parameters("k")
    lin = ds.StateSpace([sign * k * z], [z]).linearize(x0={z: 0})
    assert lin.subs({k: R(1, 10**400)}).stability() == expected


@pytest.mark.parametrize("A, expected, why", [
    # two identical undamped oscillators: +-j double, but semisimple (two eigenvectors)
    ([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0]], "marginal", "semisimple"),
    # an oscillator driving an identical one at resonance: x = t sin t grows (Jordan at +-j)
    ([[0, 1, 1, 0], [-1, 0, 0, 1], [0, 0, 0, 1], [0, 0, -1, 0]], "unstable", "resonance"),
    # companion matrix of s^4 + 1: roots exp(+-j pi/4) lie in the right half-plane
    ([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, 0, 0]], "unstable", "s^4+1"),
    # s^2 + sqrt(3) s + sqrt(2): positive coefficients of a quadratic, Hurwitz
    ([[0, 1], [-sp.sqrt(2), -sp.sqrt(3)]], "stable", "algebraic damped"),
    # s^2 + sqrt(2): roots +-j 2^(1/4), simple, on the axis
    ([[0, 1], [-sp.sqrt(2), 0]], "marginal", "algebraic undamped"),
    # a free integrator beside a damped one: 0 simple
    ([[0, 1], [0, -1]], "marginal", "free angle, damped speed"),
    # z1' = z2, z2' = -z2 + z3, z3' = 0: z3 = c, z2 -> c, z1 ~ c t through the stable block
    ([[0, 1, 0], [0, -1, 1], [0, 0, 0]], "unstable", "drift through a stable block"),
])
def test_exact_and_float_stability_agree_with_the_closed_form(A, expected, why):
    lin = linear(A)
    assert lin.stability() == expected, why
    assert linear(sp.Matrix(A).evalf()).stability() == expected, why


def test_exact_stability_agrees_with_eigenvalues_far_from_the_axis():
    # random integer matrices whose eigenvalues are not near the axis: the sign of the
    # largest real part from LAPACK (reference) decides without doubt
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 20:
        A = rng.integers(-4, 5, size=(4, 4))
        w = np.linalg.eigvals(A.astype(float))
        if np.min(np.abs(w.real)) < 1e-3:
            continue
        checked += 1
        expected = "unstable" if np.max(w.real) > 0 else "stable"
        assert linear(sp.Matrix(A)).stability() == expected, A


# -- 2. frequency response where A is singular ------------------------------------------
def dc_motor():
    R_, L, Km, Kb, J, f = ds.parameters("R L K_m K_b J f")
    u = ds.inputs("u")
    net = ds.Network().add(ds.VoltageSource(u, "a"),
                           ds.DCMachine(R=R_, L=L, Km=Km, Kb=Kb, p="a", shaft="w"),
                           ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
    lin = net.state_space(outputs=["w.v", "R.i"]).linearize(x0={})
    values = {R_: 1.0, L: 0.01, Km: 0.05, Kb: 0.05, J: 0.01, f: 0.02}
    return lin.subs(values), u


def test_dc_gain_is_finite_when_the_free_angle_does_not_reach_the_output():
    # speed / voltage at DC: Km / (R f + Kb Km) (the motor's steady state); A has a zero
    # eigenvalue (the shaft angle) that the speed output does not see
    nl, u = dc_motor()
    assert np.sum(np.abs(nl.eigenvalues()) < 1e-12) == 1
    gain = 0.05 / (1.0 * 0.02 + 0.05 * 0.05)
    G0 = nl.frequency_response([0.0], input=u, output="w.v")
    assert G0 == pytest.approx([gain], rel=1e-12)
    # and the current's DC gain is f / (R f + Kb Km)
    I0 = nl.frequency_response([0.0], input=u, output="R.i")
    assert I0 == pytest.approx([0.02 / (1.0 * 0.02 + 0.05 * 0.05)], rel=1e-12)
    # continuous with the regular solve just beside omega = 0
    assert nl.frequency_response([1e-9], input=u, output="w.v") == pytest.approx(G0, rel=1e-8)
    # both outputs at once, shape (frequencies, outputs, inputs)
    assert nl.frequency_response([0.0, 1.0]).shape == (2, 2, 1)


def test_a_pole_that_reaches_the_output_is_still_refused():
    # a free mass: position / force = 1 / (m s^2), infinite at omega = 0
    x = ds.coordinates("x")
    m = ds.parameters("m")
    F = ds.inputs("F")
    ss = ds.Lagrangian(T=m * x.diff(t) ** 2 / 2, forces={x: F}).equations()\
        .state_space(outputs={"x": x})
    lin = ss.linearize(x0={x: 0}).subs({m: 2.0})
    with pytest.raises(ds.ModelError, match="from input F to output x is infinite at omega = 0"):
        lin.frequency_response([0.0], input=F, output="x")
    assert lin.frequency_response([2.0], input=F, output="x") == pytest.approx([-1 / 8])


# -- 3. parameter assumptions everywhere -------------------------------------------------
def mass_spring():
    x = ds.coordinates("x")
    M, K = ds.parameters("M K")
    ss = ds.Lagrangian(T=M * x.diff(t) ** 2 / 2, V=K * x**2 / 2).equations().state_space()
    return ss, x, M, K


@pytest.mark.parametrize("how", ["subs", "linearize", "equilibria", "trim"])
def test_a_negative_value_for_a_positive_parameter_is_refused_by_every_analysis(how):
    # M is declared positive: SymPy may have simplified sqrt(M**2) to M, wrong for M = -1
    ss, x, M, K = mass_spring()
    bad = {M: -1, K: 1}
    run = {"subs": lambda: ss.linearize(x0={x: 0}).subs(bad),
           "linearize": lambda: ss.linearize(x0={x: 0}, params=bad),
           "equilibria": lambda: ss.equilibria(params=bad),
           "trim": lambda: ss.trim(params=bad)}[how]
    with pytest.raises(ds.ParameterError, match="M is declared positive.*-1 is negative"):
        run()


def test_subs_refuses_complex_and_provably_negative_values_and_keeps_good_ones():
    ss, x, M, K = mass_spring()
    lin = ss.linearize(x0={x: 0})
    with pytest.raises(ds.ParameterError, match="M is declared real.*not real"):
        lin.subs({M: 1 + 1j})
    with pytest.raises(ds.ParameterError, match="M is declared positive.*-K is negative"):
        lin.subs({M: -K})
    with pytest.raises(ds.ParameterError, match="declared positive"):
        lin.subs({M: -R(1, 10**400)})  # negative however small
    # 2K is positive: A[1, 0] = -K/M = -1/2 exactly
    assert lin.subs({M: 2 * K}).A[1, 0] == R(-1, 2)
    # a numeric string is a number (catalogue rows pass '9.81'); 0 is the positive limit
    assert lin.subs({M: "2", K: 1}).A[1, 0] == pytest.approx(-0.5)


def test_bools_are_refused_as_parameter_values():
    ss, x, M, K = mass_spring()
    with pytest.raises(ds.ParameterError, match="M = True is a bool"):
        ss.linearize(x0={x: 0}, params={M: True, K: 1})
    with pytest.raises(ds.ParameterError, match="K = False is a bool"):
        ss.linearize(x0={x: 0}).subs({K: False})
    with pytest.raises(ds.ParameterError, match="M = True is a bool"):
        ss.simulate(0.1, x0={x: 1, x.diff(t): 0}, params={M: True, K: 1})


def test_simulate_keeps_its_assumption_message_and_accepts_numeric_strings():
    ss, x, M, K = mass_spring()
    with pytest.raises(ds.ParameterError,
                       match=r"M is declared positive, and the value -1 is negative"):
        ss.simulate(0.1, x0={x: 1, x.diff(t): 0}, params={M: -1, K: 1})
    # x = cos(sqrt(K/M) t) with K/M = 4: x(0.5) = cos(1)
    r = ss.simulate(0.5, x0={x: 1, x.diff(t): 0}, params={M: "0.25", K: 1}, t_eval=[0.5],
                    rtol=1e-11, atol=1e-13)
    assert r["x"][-1] == pytest.approx(np.cos(1.0), abs=1e-8)

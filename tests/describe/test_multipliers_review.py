"""A model formed with constraints="multipliers" holds its constraints phi(q, t) = 0.

Only phi'' = 0 enters the accelerations, so E x' = phi alone admits states off the
constraint (another rod length); the contract carries phi = 0 and Phi q' + phi_t = 0 as
invariants, and equilibria, trim, linearize and simulate are held to them.
"""

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def _pendulum(baumgarte=(0, 0)):
    """A point mass on a rod of length l in Cartesian coordinates X, Y (Y up)."""
    X, Y = ds.coordinates("X Y")
    m, l, g = ds.parameters("m l g")
    eom = ds.Lagrangian(T=m * (X.diff(t) ** 2 + Y.diff(t) ** 2) / 2, V=m * g * Y,
                        constraints=[X**2 + Y**2 - l**2]).equations()
    return eom.state_space(constraints="multipliers", baumgarte=baumgarte), X, Y, l, g


def test_the_rod_length_is_a_parameter_and_the_constraints_are_invariants():
    # l appears only in the constraint X^2 + Y^2 = l^2 (and m cancels): the model's
    # parameters are exactly g and l, and the contract lists phi and phi'
    ssm, X, Y, l, g = _pendulum()
    assert [p.name for p in ssm.parameters] == ["g", "l"]
    inv = [ssm.table.to_sympy(h) for h in ssm.contract.invariants]
    assert sp.expand(inv[0] - (X**2 + Y**2 - l**2)) == 0
    assert sp.expand(inv[1] - 2 * (X * X.diff(t) + Y * Y.diff(t))) == 0
    # a model without constraints has none
    x = ds.coordinates("x")
    k = ds.parameters("k")
    free = ds.Lagrangian(x.diff(t) ** 2 / 2, k * x**2 / 2).equations().state_space()
    assert free.contract.invariants == ()


def test_equilibria_lie_on_the_circle():
    # the pendulum rests straight down or straight up: (X, Y) = (0, -l), (0, l), at rest;
    # without the constraint every (0, Y) would pass
    ssm, X, Y, l, g = _pendulum()
    eqs = ssm.equilibria()
    found = {(e[X], e[Y], e[X.diff(t)], e[Y.diff(t)]) for e in eqs}
    assert found == {(0, -l, 0, 0), (0, l, 0, 0)}
    assert all(not fr for fr in eqs.free)


def test_trim_converges_onto_the_circle():
    # with X = 0 held, the only equilibria near Y = -0.9 is Y = -l = -1 (the rod length)
    ssm, X, Y, l, g = _pendulum()
    op = ssm.trim(fixed={X: 0}, guess={Y: -0.9}, params={g: 9.81, l: 1.0})
    assert op.x0[Y] == pytest.approx(-1.0, abs=1e-9)


def test_linearize_refuses_a_point_off_the_constraint():
    # (0, -2l) is not on X^2 + Y^2 = l^2: the residual there is 4l^2 - l^2 = 3l^2
    ssm, X, Y, l, g = _pendulum()
    with pytest.raises(ds.ModelError, match=r"X\*\*2 \+ Y\*\*2 - l\*\*2 = 0: it is 3\*l\*\*2"):
        ssm.linearize(x0={X: 0, Y: -2 * l})
    # a velocity across the rod violates the velocity form 2 X X' + 2 Y Y' = 0
    with pytest.raises(ds.ModelError, match="velocity form"):
        ssm.linearize(x0={X: 0, Y: -l, "Y_dot": 1}, affine=True)


def test_linearization_on_the_circle_is_the_small_angle_pendulum():
    # X = l sin(theta) ~ l theta: X'' = -(g/l) X, so in the independent coordinate X the
    # linear model is A = [[0, 1], [-g/l, 0]] (hanging) and [[0, 1], [g/l, 0]] (inverted);
    # the constraint's own direction (a Jordan block at 0) is not part of it
    ssm, X, Y, l, g = _pendulum()
    down = ssm.linearize(x0={X: 0, Y: -l})
    assert down.state_names == ("X", "X_dot")
    assert sp.simplify(down.A - sp.Matrix([[0, 1], [-g / l, 0]])) == sp.zeros(2, 2)
    assert down.stability() == "marginal"
    up = ssm.linearize(x0={X: 0, Y: l})
    assert sp.simplify(up.A - sp.Matrix([[0, 1], [g / l, 0]])) == sp.zeros(2, 2)
    assert up.stability() == "unstable"
    # numerically: eigenvalues +-i sqrt(g/l)
    ev = np.sort_complex(np.array(down.subs({g: 9.81, l: 0.5}).eigenvalues(), dtype=complex))
    np.testing.assert_allclose(ev, [-1j * np.sqrt(9.81 / 0.5), 1j * np.sqrt(9.81 / 0.5)],
                               atol=1e-12)


def test_baumgarte_terms_do_not_change_the_linear_model_on_the_constraint():
    # phi'' + 2 a phi' + b^2 phi = 0 only moves the eigenvalues of the drift off the
    # constraint, which the reduction leaves out: the same A as with (0, 0)
    ssm, X, Y, l, g = _pendulum(baumgarte=(5, 5))
    A = ssm.linearize(x0={X: 0, Y: -l}).A
    assert sp.simplify(A - sp.Matrix([[0, 1], [-g / l, 0]])) == sp.zeros(2, 2)


def test_linear_constraint_with_a_force_reduces_to_the_shared_coordinate():
    # two springs k1, k2 on X and Y, the mass held on the line X = Y (s = X = Y), force F on
    # X: 2 m s'' = -(k1 + k2) s + F, so A = [[0, 1], [-(k1+k2)/(2m), 0]], B = [0, 1/(2m)]
    X, Y = ds.coordinates("X Y")
    m, k1, k2 = ds.parameters("m k1 k2")
    F = ds.inputs("F")
    eom = ds.Lagrangian(T=m * (X.diff(t) ** 2 + Y.diff(t) ** 2) / 2,
                        V=k1 * X**2 / 2 + k2 * Y**2 / 2, forces={X: F},
                        constraints=[X - Y]).equations()
    ssm = eom.state_space(constraints="multipliers", outputs={"Y": Y})
    lm = ssm.linearize()
    assert lm.state_names == ("X", "X_dot")
    w2 = (k1 + k2) / (2 * m)
    assert sp.simplify(lm.A - sp.Matrix([[0, 1], [-w2, 0]])) == sp.zeros(2, 2)
    assert sp.simplify(lm.B - sp.Matrix([0, 1 / (2 * m)])) == sp.zeros(2, 1)
    assert lm.C == sp.Matrix([[1, 0]])  # Y = X on the line
    # the same with numbers (the numeric path of the reduction)
    lmn = ssm.linearize(params={m: 2.0, k1: 3.0, k2: 5.0})
    np.testing.assert_allclose(np.array(lmn.A, dtype=float), [[0, 1], [-2.0, 0]], atol=1e-12)
    np.testing.assert_allclose(np.array(lmn.B, dtype=float), [[0], [0.25]], atol=1e-12)


def test_affine_model_off_equilibrium_is_refused():
    # on the circle but swinging: the tangent space moves along the motion, so there is no
    # reduced affine model; the error points to independent coordinates
    ssm, X, Y, l, g = _pendulum()
    with pytest.raises(ds.ModelError, match="constraints='eliminate'"):
        ssm.linearize(x0={X: l, Y: 0}, affine=True)


def test_simulate_refuses_a_start_off_the_constraint():
    # (0.5, -0.5) has radius 0.707, not l = 1: the run would follow a shorter rod
    ssm, X, Y, l, g = _pendulum()
    vals = {g: 9.81, l: 1.0}
    with pytest.raises(ds.ModelError, match=r"X\*\*2 \+ Y\*\*2 - l\*\*2 = 0 is -0\.5.*start "
                                            "on the constraint"):
        ssm.simulate(1.0, x0={X: 0.5, Y: -0.5, "X_dot": 0, "Y_dot": 0}, params=vals)
    # a radial velocity (along the rod) has 2 X X' + 2 Y Y' = -2 at (0, -1) with Y' = 1
    with pytest.raises(ds.ModelError, match=r"2\*X\*X' \+ 2\*Y\*Y' = 0 is -2"):
        ssm.simulate(1.0, x0={X: 0, Y: -1, "X_dot": 0, "Y_dot": 1.0}, params=vals)
    # the rod length must be given: it is a parameter
    with pytest.raises(ds.ParameterError, match="parameter.*l"):
        ssm.simulate(1.0, x0={X: 0, Y: -1, "X_dot": 0, "Y_dot": 0}, params={g: 9.81})
    # a batch names the member that starts off the circle
    with pytest.raises(ds.ModelError, match="batch member 1"):
        ssm.simulate_batch(1.0, x0={X: np.array([0, 0.5]), Y: np.array([-1, -0.5]),
                                    "X_dot": 0, "Y_dot": 0}, params=vals)


def test_simulation_on_the_circle_matches_the_angle_pendulum():
    # started on the circle the Cartesian model is the pendulum theta'' = -(g/l) sin theta
    from scipy.integrate import solve_ivp

    ssm, X, Y, l, g = _pendulum()
    th0, lv = 0.5, 1.0
    r = ssm.simulate(2.0, x0={X: lv * np.sin(th0), Y: -lv * np.cos(th0), "X_dot": 0,
                              "Y_dot": 0}, params={g: 9.81, l: lv}, rtol=1e-10, atol=1e-12,
                     t_eval=[2.0])
    th = solve_ivp(lambda _, z: [z[1], -9.81 / lv * np.sin(z[0])], (0, 2), [th0, 0],
                   rtol=1e-12, atol=1e-13, t_eval=[2.0]).y[0, -1]
    assert r["X"][-1] == pytest.approx(lv * np.sin(th), abs=1e-7)
    assert r["Y"][-1] == pytest.approx(-lv * np.cos(th), abs=1e-7)


@pytest.mark.slow
def test_a_run_that_drifts_off_the_constraint_names_it():
    # Baumgarte with a negative alpha makes phi'' = 40 phi': the rounding drift grows as
    # e^(40 t) until the run blows up; its message names the constraint it left
    ssm, X, Y, l, g = _pendulum(baumgarte=(-20, 0))
    with pytest.raises(ds.SimulationError, match=r"left the constraints there: the constraint "
                                                 r"X\*\*2 \+ Y\*\*2 - l\*\*2 = 0 is"):
        ssm.simulate(10.0, x0={X: np.sin(0.5), Y: -np.cos(0.5), "X_dot": 0, "Y_dot": 0},
                     params={g: 9.81, l: 1.0})


@pytest.mark.slow
def test_a_moving_constraint_is_held_in_its_velocity_form_too():
    # X - Y = sin t: its velocity form X' - Y' = cos t (phi_t enters); a start at rest
    # violates it at t = 0 by -1, while X' = 1, Y' = 0 satisfies it and then the motion
    # matches the model with Y eliminated (Y = X - sin t)
    X, Y = ds.coordinates("X Y")
    m, k = ds.parameters("m k")
    eom = ds.Lagrangian(T=m * (X.diff(t) ** 2 + Y.diff(t) ** 2) / 2, V=k * (X**2 + Y**2) / 2,
                        constraints=[X - Y - sp.sin(t)]).equations()
    ssm = eom.state_space(constraints="multipliers")
    vals = {m: 1.0, k: 2.0}
    with pytest.raises(ds.ModelError, match=r"X' - Y' - cos\(t\) = 0 is -1"):
        ssm.simulate(1.0, x0={X: 0, Y: 0, "X_dot": 0, "Y_dot": 0}, params=vals)
    opts = dict(params=vals, rtol=1e-11, atol=1e-12, t_eval=[3.0])
    r = ssm.simulate(3.0, x0={X: 0, Y: 0, "X_dot": 1, "Y_dot": 0}, **opts)
    ref = eom.state_space().simulate(3.0, x0={X: 0, "X_dot": 1}, **opts)
    assert r["X"][-1] == pytest.approx(ref["X"][-1], abs=1e-8)
    assert r["Y"][-1] == pytest.approx(ref["X"][-1] - np.sin(3.0), abs=1e-8)


def test_independent_coordinates_undecidable_for_a_real_rod_length_are_refused():
    # with l only real (it may be 0), dphi/dY = 2Y = -2l at (0, -l) may vanish and
    # dphi/dX = 0 does: no choice of independent coordinate is provable, so no answer
    X, Y = ds.coordinates("X Y")
    m, g = ds.parameters("m g")
    lr = ds.parameters("l", real=True)
    ssm = ds.Lagrangian(T=m * (X.diff(t) ** 2 + Y.diff(t) ** 2) / 2, V=m * g * Y,
                        constraints=[X**2 + Y**2 - lr**2]).equations()\
        .state_space(constraints="multipliers")
    with pytest.raises(ds.ModelError, match=r"cannot decide which coordinates.*-2\*l"):
        ssm.linearize(x0={X: 0, Y: -lr})
    A = ssm.linearize(x0={X: 0, Y: -1}, params={lr: 1.0, g: 9.81}).A
    np.testing.assert_allclose(np.array(A, dtype=float), [[0, 1], [-9.81, 0]], atol=1e-12)

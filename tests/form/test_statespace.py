"""StateSpace built by hand: equilibria (none, several, families), trim, state selection."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.examples import pendulum
from tests.helpers import same

t = ds.t


def test_quadratic_equilibria_depend_on_the_input():
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([x**2 + u], [x], inputs=[u])
    eqs = ss.equilibria()
    assert sorted((e[x] for e in eqs), key=str) == sorted([-sp.sqrt(-u), sp.sqrt(-u)], key=str)
    none = ss.equilibria(inputs={u: 1})
    assert none == [] and "no real solution" in none.reason and "x**2 + 1" in none.reason
    two = ss.equilibria(inputs={u: -4})
    assert sorted(e[x] for e in two) == [-2, 2]


def test_free_mass_at_rest_is_a_family_of_equilibria():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    F = ds.inputs("F")
    ss = ds.Lagrangian(m * x.diff(t) ** 2 / 2, forces={x: F}).equations().state_space()
    (eq,) = ss.equilibria(inputs={F: 0})
    assert eq[x.diff(t)] == 0 and eq[x] == x
    assert ss.equilibria(inputs={F: 0}).free == [[x]]
    assert ss.equilibria(inputs={F: 1}) == []


def test_trim_pendulum_held_by_torque():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    vals = {ex.m: 2.0, ex.l: 0.5, ex.g: 9.81, ex.c: 0.1}
    op = ss.trim(fixed={ex.tau: 1.5}, guess={ex.theta: 0.1}, params=vals)
    assert op.x0[ex.theta] == pytest.approx(np.arcsin(1.5 / (2.0 * 9.81 * 0.5)), abs=1e-12)
    # ... or find the torque that holds a given angle.
    op2 = ss.trim(fixed={"theta": 0.3}, params=vals)
    assert op2.u0[ex.tau] == pytest.approx(2.0 * 9.81 * 0.5 * np.sin(0.3), rel=1e-12)
    lin = ss.linearize(op2, params=vals)
    assert lin.stability() == "stable"


def test_trim_says_plainly_when_there_is_no_equilibrium():
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([x**2 + u], [x], inputs=[u])
    with pytest.raises(ds.EquilibriumError, match="no equilibrium.*u fixed"):
        ss.trim(fixed={u: 1.0}, guess={x: 0.5})


def test_outputs_and_states_by_name():
    ex = pendulum()
    ss = ex.model.equations().state_space(
        outputs={"height": -ex.l * sp.cos(ex.theta), "alpha": ex.theta.diff(t, 2)})
    assert same(ss.outputs["height"], -ex.l * sp.cos(ex.theta))
    assert same(ss.outputs["alpha"], ss.f[1])
    lin = ss.linearize()
    assert same(lin.C, sp.Matrix([[0, 0], [-ex.g / ex.l, -ex.c / (ex.m * ex.l**2)]]))
    assert same(lin.D, sp.Matrix([[0], [1 / (ex.m * ex.l**2)]]))


def test_state_that_others_depend_on_cannot_be_dropped():
    ex = pendulum()
    with pytest.raises(ds.ModelError, match="theta cannot be dropped"):
        ex.model.equations().state_space(states=["theta_dot"])


def test_printing_is_readable():
    ex = pendulum()
    eom = ex.model.equations()
    assert "theta''" in str(eom)
    assert r"\ddot{\theta}" in eom._repr_latex_()
    ss = eom.state_space()
    assert "d/dt theta_dot" in str(ss)
    assert ss._repr_latex_().startswith("$")
    assert "A =" in str(ss.linearize())
    eqs = ss.equilibria(inputs={ex.tau: 0})
    assert r"\theta = \pi" in eqs._repr_latex_() and "theta = pi" in str(eqs)


def test_large_mass_matrices_print_in_implicit_form():
    # the explicit f of a 3-link pendulum needs a symbolic 3x3 solve: the printed form keeps
    # E(x) x' = phi, and f itself is solved without a costly common denominator
    from dynsim.examples import n_link_pendulum

    ss = n_link_pendulum(3).model.equations().state_space()
    assert "E(x) x' = phi" in str(ss)
    assert ss.f.shape == (6, 1)
    E, phi = ss.implicit
    vals = {**{q: 0.1 * (k + 1) for k, q in enumerate(ss.states)}}
    np_f = (E.subs(vals).inv() * phi.subs(vals)).subs({s: 1 for s in ss.parameters})
    got = ss.f.subs(vals).subs({s: 1 for s in ss.parameters})
    assert all(abs(float(a - b)) < 1e-12 for a, b in zip(got, np_f))


def test_an_output_named_like_a_state_but_another_quantity_is_refused():
    """A run's column x is the state x: an output x = 2x would be hidden behind it (found by
    the sensitivity work: the run showed the state under the output's name)."""
    x = sp.Symbol("x")
    with pytest.raises(ds.ModelError, match="output x is named like the state x"):
        ds.StateSpace([-x], [x], outputs={"x": 2 * x})
    with pytest.raises(ds.ModelError, match="output x is named twice"):
        ds.StateSpace([-x], [x], outputs=["x", "x"])
    assert ds.StateSpace([-x], [x], outputs={"x": x, "y": 2 * x}).output_names == ["x", "y"]


@pytest.mark.slow
def test_new_states_are_judged_independent_whatever_their_units():
    """A state in other units (an inductor current has entries 1/L, a capacitor voltage 1)
    scales its row of the Jacobian; the rank test weighs each row by its own length, so
    states 1e-6 x1 and 1e6 (x1 + x2) are independent and 1e6 x1 beside 1e-6 x1 is not."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    x1, x2 = sp.symbols("x1 x2", real=True)
    ss = ds.StateSpace([x2, -x1 - x2], [x1, x2])

    @settings(max_examples=25, deadline=None)
    @given(a=st.integers(-9, 9), b=st.integers(-9, 9))
    def check(a, b):
        sa, sb = sp.Integer(10) ** a, sp.Integer(10) ** b
        z = ss.in_states([("z1", sa * x1), ("z2", sb * (x1 + x2))])
        assert z.state_names == ["z1", "z2"]
        z1, z2 = z.states
        # z1' = sa x2 = sa (z2/sb - z1/sa)
        assert sp.simplify(z.f[0] - (sa * z2 / sb - z1)) == 0
        with pytest.raises(ds.ModelError, match="state z2 depends on z1"):
            ss.in_states([("z1", sa * x1), ("z2", sb * x1)])

    check()


@settings(max_examples=25, deadline=None)
@given(bad=st.sampled_from([sp.nan, sp.oo, -sp.oo, sp.zoo]),
       where=st.sampled_from(["rate", "output", "mass"]))
def test_a_nonfinite_coefficient_in_a_hand_written_model_is_refused(bad, where):
    """Review F-3, the same class as in H: a NaN or infinity in a rate, an output or E
    (x' = nan*x folds to x' = nan) is refused naming the entry, never simulated."""
    x, y = sp.symbols("x y", real=True)
    names = {"rate": r"f\[0\]", "output": "output z", "mass": r"E\[0, 0\]"}
    with pytest.raises(ds.ModelError, match=names[where] + ".*(NaN|infinit)"):
        if where == "rate":
            ds.StateSpace([bad * x + 1, -y], [x, y])
        elif where == "output":
            ds.StateSpace([-x, -y], [x, y], outputs={"z": bad * x})
        else:
            ds.StateSpace.from_implicit([[1 + bad * x**2, 0], [0, 1]], [-x, -y], [x, y])


def test_a_switched_models_no_law_guard_is_not_a_nonfinite_coefficient():
    """The NaN value of a switched model's Piecewise guard (no mode holds there) is where
    the model holds, not a coefficient: Switched models still build."""
    x = sp.Symbol("x", real=True)
    sw = sp.Piecewise((-x, x > 0), (-2 * x, x <= 0), (sp.nan, True), evaluate=False)
    ss = ds.StateSpace([sw], [x])
    assert ss.state_names == ["x"]


def test_an_output_list_naming_one_output_twice_is_refused():
    """Review F-4's class in StateSpace: outputs=[x, 'x'] named two outputs 'x' and the
    second replaced the first without a word; refused naming it."""
    x = sp.Symbol("x", real=True)
    with pytest.raises(ds.ModelError, match="output x is named twice"):
        ds.StateSpace([-x], [x], outputs=[x, "x"])


def test_the_state_space_is_formed_from_the_published_backend_forms():
    """StateSpace.from_equations(eom) is eom.state_space(), built on eom.backend_mass and
    eom.backend_forcing (M and F over the backend symbols), which equal M and F."""
    from dynsim.examples import pendulum

    eom = pendulum().model.equations()
    a, b = ds.StateSpace.from_equations(eom), eom.state_space()
    assert a.state_names == b.state_names
    assert all(sp.simplify(x - y) == 0 for x, y in zip(a.f, b.f, strict=True))
    M = sp.Matrix(len(eom.coordinates), len(eom.coordinates),
                  lambda i, j: eom.table.to_sympy(eom.backend_mass[i][j]))
    assert sp.simplify(M - eom.mass_matrix) == sp.zeros(*M.shape)
    F = sp.Matrix([eom.table.to_sympy(f) for f in eom.backend_forcing])
    assert sp.simplify(F - eom.forcing) == sp.zeros(*F.shape)

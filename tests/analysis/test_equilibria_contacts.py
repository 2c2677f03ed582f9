"""Equilibria, trim and linearize of models with unilateral contacts (issue 8: stops, cables,
backlash).

A contact keeps a gap g(q) >= 0 with a force lambda doing virtual work lambda dg; at rest
Signorini's conditions hold: either open (lambda = 0, g >= 0) or closed (g = 0, lambda >=
0) (B. Brogliato, Nonsmooth Mechanics, 2016). Every expected value below is derived by
hand from the Newton equation of the example, written in the comment of each test, and
compared exactly (SymPy differences that simplify to 0) or to a hand-computed float.
"""

import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.errors import EquilibriumError, ModelError
from dynsim.core.symbols import Held

t = ds.t


def same(a, b) -> bool:
    return sp.simplify(sp.sympify(a) - sp.sympify(b)) == 0


def hanging(m, g, k, lower=None, upper=None, force=None):
    """m x'' = -k x - m g (+ F) + lambda_lower - lambda_upper: a mass on a spring to ground
    (rest length at x = 0) under gravity, with end stops lower <= x <= upper."""
    net = ds.Network("hang")
    net.add(ds.Mass(m, "x", gravity=-g), ds.Spring(k, "x"),
            ds.Stop("x", lower=lower, upper=upper, name="stop"))
    if force is not None:
        net.add(ds.Force(force, "x"))
    return net.state_space()


def ball(m, g, lower):
    """m h'' = -m g + lambda, h >= lower: a ball on a floor under gravity alone."""
    net = ds.Network("ball")
    net.add(ds.Mass(m, "h", gravity=-g), ds.Stop("h", lower=lower, name="floor"))
    return net.state_space()


# -- equilibria -----------------------------------------------------------------------------
def test_a_ball_on_a_floor_rests_on_it_with_its_weight():
    # open: lambda = 0 leaves -m g = 0, impossible for m, g > 0 (no free equilibrium, not
    # "h free"); closed: h = lo and lambda = m g >= 0, proven by the assumptions
    m, g = ds.parameters("m g")
    lo = ds.parameters("lo", real=True)
    eq = ball(m, g, lo).equilibria()
    h = ds.coordinates("h")
    assert len(eq) == 1
    assert same(eq[0][h], lo) and eq[0][h.diff(t)] == 0
    (c,) = eq.contacts[0]
    assert c.closed and c.part == "floor (lower)" and c.condition is None
    assert same(c.force, m * g) and c.gap == 0
    assert "floor (lower) closed, force g*m" in str(eq)


def test_a_ball_with_float_values_rests_with_force_m_g():
    eq = ball(2.0, 9.81, 0.5).equilibria()
    h = ds.coordinates("h")
    assert len(eq) == 1
    assert float(eq[0][h]) == pytest.approx(0.5, rel=1e-14)
    assert float(eq.contacts[0][0].force) == pytest.approx(2.0 * 9.81, rel=1e-14)


@pytest.mark.parametrize("lo, closed", [(-3, False), (-1, True)])
def test_a_hanging_mass_meets_a_stop_only_when_the_stop_is_above_its_free_rest_point(lo, closed):
    # m = 1, g = 10, k = 5: free rest point x = -m g/k = -2. A lower stop at -3 (below it)
    # is never touched: the one equilibrium is x = -2, gap -2 - (-3) = 1 (the closed case
    # x = -3 would need lambda = m g + k lo = -5 < 0, a pull). A stop at -1 (above it)
    # holds the mass: x = -1 with lambda = 10 - 5 = 5 (the free point -2 would penetrate it)
    eq = hanging(1, 10, 5, lower=lo).equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 1
    (c,) = eq.contacts[0]
    assert c.closed is closed and c.condition is None
    if closed:
        assert eq[0][x] == -1 and c.force == 5 and c.gap == 0
    else:
        assert eq[0][x] == -2 and c.gap == 1 and c.force == 0


def test_a_stop_exactly_at_the_free_rest_point_gives_one_touching_equilibrium():
    # lo = -2 = -m g/k: the open case (gap 0) and the closed one (force 0) are the same point
    eq = hanging(1, 10, 5, lower=-2).equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 1 and eq[0][x] == -2
    (c,) = eq.contacts[0]
    assert c.gap == 0 and c.force == 0


def test_with_a_symbolic_stop_both_cases_are_kept_with_complementary_conditions():
    # open: x = -m g/k needs gap -m g/k - lo >= 0; closed: x = lo needs lambda =
    # m g + k lo >= 0. The two conditions are k * (first) = -(second): exactly one holds
    # (both on the boundary), so neither solution may be dropped nor kept unconditionally
    m, g, k = ds.parameters("m g k")
    lo = ds.parameters("lo", real=True)
    eq = hanging(m, g, k, lower=lo).equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 2
    (free,), (rest,) = eq.contacts
    assert not free.closed and same(eq[0][x], -m * g / k)
    assert same(free.condition.lhs, -m * g / k - lo) and free.condition.rhs == 0
    assert rest.closed and same(eq[1][x], lo) and same(rest.force, m * g + k * lo)
    assert same(rest.condition.lhs, m * g + k * lo)
    assert same(k * free.condition.lhs + rest.condition.lhs, 0)
    assert "if" in str(eq) and "give numeric params=" in eq.reason


def test_a_cable_holds_a_hanging_mass_taut_with_its_weight():
    # Cable(L, ground, x): stretch 0 - x <= L, i.e. x >= -L; m x'' = -m g + T.
    # Slack (T = 0): -m g = 0, impossible; taut: x = -L, T = m g >= 0
    m, g, L = ds.parameters("m g L")
    net = ds.Network("rope")
    net.add(ds.Mass(m, "x", gravity=-g), ds.Cable(L, "ground", "x", name="rope"))
    eq = net.state_space().equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 1
    assert same(eq[0][x], -L)
    (c,) = eq.contacts[0]
    assert c.closed and same(c.force, m * g) and c.condition is None
    assert "rope (taut) closed, force g*m" in str(eq)


def test_two_stops_and_a_force_give_three_cases_with_their_conditions():
    # m x'' = F - k x + lambda_l - lambda_u, -1 <= x <= 3 (F an input, k > 0).
    # Both open: x = F/k, gaps F/k + 1 and 3 - F/k; lower closed: x = -1, lambda_l = -k - F;
    # upper closed: x = 3, lambda_u = F - 3 k; both closed needs -1 = 3: none
    k = ds.parameters("k")
    F = ds.inputs("F")
    ss = hanging(1, 0, k, lower=-1, upper=3, force=F)
    x = ds.coordinates("x")
    eq = ss.equilibria()
    assert len(eq) == 3
    by_x = {str(e[x]): cs for e, cs in zip(eq, eq.contacts, strict=True)}
    free = by_x[str(F / k)]
    assert [c.closed for c in free] == [False, False]
    assert same(free[0].gap, F / k + 1) and same(free[1].gap, 3 - F / k)
    low = by_x["-1"]
    assert low[0].closed and same(low[0].force, -k - F) and same(low[1].gap, 4)
    high = by_x["3"]
    assert high[1].closed and same(high[1].force, F - 3 * k) and same(high[0].gap, 4)
    # with values, one case only: F = 20, k = 5 pushes onto the upper stop with 20 - 15 = 5
    eq = ss.equilibria(inputs={F: 20}, params={"k": 5})
    assert len(eq) == 1 and eq[0][x] == 3
    assert [c.closed for c in eq.contacts[0]] == [False, True]
    assert eq.contacts[0][1].force == 5 and eq.contacts[0][0].gap == 4


def test_gear_backlash_closes_the_side_the_torque_drives():
    # theta_a = N theta_b with backlash 1/10: gaps a/2 - b + 1/20 (lower) and b - a/2 + 1/20
    # (upper) for N = 2; torque T = 1 on a, a torsional spring 3 on b. Upper closed
    # (a/2 = b + 1/20): the torque through the teeth N T = 2 holds 3 b = 2, b = 2/3,
    # a = 2 (b + 1/20) = 43/30; on a: T - lambda/2 = 0, lambda = 2; the lower gap is
    # a/2 - b + 1/20 = 1/10 (the whole backlash)
    net = ds.Network("gear")
    net.add(ds.Inertia(1, "a", name="Ja"), ds.Inertia(1, "b", name="Jb"),
            ds.Gear(2, "a", "b", backlash=sp.Rational(1, 10)), ds.TorsionalSpring(3, "b"),
            ds.Torque(1, "a"))
    eq = net.state_space().equilibria()
    a, b = ds.coordinates("a b")
    assert len(eq) == 1
    assert eq[0][a] == sp.Rational(43, 30) and eq[0][b] == sp.Rational(2, 3)
    lower, upper = eq.contacts[0]
    assert not lower.closed and lower.gap == sp.Rational(1, 10)
    assert upper.closed and upper.force == 2


def test_a_slack_pulley_between_two_sprung_masses_goes_taut():
    # Pulley(a, b, slack=True): gap -(x_a + x_b) >= 0, force -T on each end. Each end:
    # x'' = 10 - 5 x - T. Slack (T = 0): x_a = x_b = 2, gap -4 < 0, penetrated: dropped.
    # Taut: x_a + x_b = 0 and 10 - 5 x_a = 10 - 5 x_b = T give x_a = x_b = 0, T = 10
    net = ds.Network("atwood")
    net.add(ds.Mass(1, "a", gravity=10, name="ma"), ds.Mass(1, "b", gravity=10, name="mb"),
            ds.Pulley("a", "b", slack=True), ds.Spring(5, "a", name="ka"),
            ds.Spring(5, "b", name="kb"))
    ss = net.state_space()
    eq = ss.equilibria()
    a, b = ds.coordinates("a b")
    assert len(eq) == 1 and eq[0][a] == 0 and eq[0][b] == 0
    (c,) = eq.contacts[0]
    assert c.closed and c.force == 10
    assert r"\text{(pulley (taut) closed, force 10)}" in eq._repr_latex_()
    op = ss.trim(guess={"a": 1.0, "b": 1.0})
    assert by_part(op)["pulley (taut)"] == pytest.approx(10.0, rel=1e-12)
    assert op.x0[a] == pytest.approx(0.0, abs=1e-12) and op.x0[b] == pytest.approx(0.0, abs=1e-12)

def test_a_ceiling_under_gravity_gives_no_equilibrium():
    # h <= 1 only: open needs -m g = 0; closed needs lambda = -m g >= 0: neither holds
    eq = hanging(1, 10, 0, upper=1).equilibria()
    assert len(eq) == 0
    assert "closed (gap 0, force >= 0)" in eq.reason


def force_name(ss, part: str) -> str:
    """The name of a contact's force symbol (lambda), from the model's parameters: the
    registry of held symbols is by name, so a second stop_lower may be stop_lower_2."""
    (h,) = [p for p in ss.contract.parameters
            if isinstance(p, Held) and p.held.part == part]
    return h.name


def test_a_contact_force_given_in_params_is_refused():
    ss = hanging(1, 10, 5, lower=-1)
    name = force_name(ss, "stop (lower)")
    with pytest.raises(ModelError, match=f"{name} .the force of stop .lower.."):
        ss.equilibria(params={name: 3})


def test_a_relay_output_is_named_as_a_condition_of_the_equilibria():
    # x'' = -x - x' + r with r the relay's held output: x = r, conditional on r
    x = ds.coordinates("x")
    r = ds.relay(x, on=1, off=-1)
    ss = ds.Newton([sp.Eq(x.diff(t, 2), -x - x.diff(t) + r)], [x]).equations().state_space()
    eq = ss.equilibria()
    assert len(eq) == 1 and eq[0][x] == r
    assert f"conditional on {r.name}" in eq.reason and "relay" in eq.reason


def test_a_stuck_band_cut_by_a_contact_is_refused_not_reported_whole():
    # m x'' = F - k x - Fs sign(x') with a wall x >= 0: the stick band [(F-Fs)/k, (F+Fs)/k]
    # may extend below the wall; reporting it whole would be wrong, so it fails closed
    m, k, Fs = ds.parameters("m k Fs")
    F = ds.inputs("F")
    net = ds.Network("fr")
    net.add(ds.Mass(m, "x"), ds.Spring(k, "x"), ds.Friction(Fs, "x"), ds.Force(F, "x"),
            ds.Stop("x", lower=0, name="wall"))
    with pytest.raises(EquilibriumError, match="wall .lower."):
        net.state_space().equilibria()


def test_an_equation_free_of_the_states_is_a_condition_not_passed_over():
    # m x'' = F with a floor x >= 0 and F an input: open needs F = 0 (then every x >= 0 is
    # at rest), closed x = 0 needs lambda = -F >= 0. SymPy's solve alone would pass over
    # F = 0 and report every x at rest for every F
    m = ds.parameters("m")
    F = ds.inputs("F")
    net = ds.Network("push")
    net.add(ds.Mass(m, "x"), ds.Force(F, "x"), ds.Stop("x", lower=0, name="floor"))
    eq = net.state_space().equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 2
    assert eq.free[0] == [x] and eq.conditions[0] == [sp.Eq(F, 0)]
    assert same(eq.contacts[0][0].condition.lhs, x)
    assert eq[1][x] == 0 and same(eq.contacts[1][0].force, -F)


# -- trim -----------------------------------------------------------------------------------
def by_part(op) -> dict:
    """The contact forces of an OperatingPoint by the contact's part name."""
    return {h.held.part: f for h, f in op.contacts.items()}


def test_trim_finds_the_resting_ball_and_its_force():
    # no free equilibrium (-m g != 0): the closed case h = 0.5, lambda = m g = 19.62
    op = ball(2.0, 9.81, 0.5).trim(guess={"h": 3.0})
    h = ds.coordinates("h")
    assert op.x0[h] == pytest.approx(0.5, abs=1e-12)
    assert by_part(op) == {"floor (lower)": pytest.approx(19.62, rel=1e-12)}
    assert "floor (lower) closed, force 19.62" in str(op)


@pytest.mark.parametrize("lo, x_e, force", [(-3.0, -2.0, 0.0), (-1.0, -1.0, 5.0)])
def test_trim_closes_a_stop_only_when_the_free_point_would_penetrate_it(lo, x_e, force):
    # as the hanging-mass equilibria above: free x = -2; a stop at -1 holds it with 5
    op = hanging(1.0, 10.0, 5.0, lower=lo).trim()
    x = ds.coordinates("x")
    assert op.x0[x] == pytest.approx(x_e, abs=1e-12)
    assert by_part(op)["stop (lower)"] == pytest.approx(force, abs=1e-12)


def test_trim_refuses_rather_than_return_a_point_that_pulls_or_penetrates():
    # a ceiling only, under gravity: free fall (no root), or closed with lambda = -10 < 0
    with pytest.raises(EquilibriumError, match="would pull"):
        hanging(1.0, 10.0, 0.0, upper=1.0).trim()


def test_trim_does_not_need_the_contact_forces_in_params():
    m, g, k = ds.parameters("m g k")
    ss = hanging(m, g, k, lower=-1)
    op = ss.trim(params={"m": 1, "g": 10, "k": 5})
    assert by_part(op)["stop (lower)"] == pytest.approx(5.0, rel=1e-12)
    name = force_name(ss, "stop (lower)")
    with pytest.raises(ModelError, match=name):
        ss.trim(params={"m": 1, "g": 10, "k": 5, name: 5})


# -- linearize ------------------------------------------------------------------------------
def test_linearize_at_an_open_contact_is_the_free_motion():
    # lower stop at -3, free rest x = -m g/k = -2 (gap 1 > 0): lambda = 0, and the linear
    # model is the free oscillator's, A = [[0, 1], [-k/m, 0]] = [[0, 1], [-5, 0]]
    ss = hanging(1, 10, 5, lower=-3)
    lin = ss.linearize({"x": -2})
    assert lin.A == sp.Matrix([[0, 1], [-5, 0]])
    # symbolically, where the assumptions decide the gap: lo = -m g/k - 1 gives gap 1
    m, g, k = ds.parameters("m g k")
    ss = hanging(m, g, k, lower=-m * g / k - 1)
    lin = ss.linearize({"x": -m * g / k})
    assert same(lin.A[1, 0], -k / m) and lin.A[0, 1] == 1 and lin.A[1, 1] == 0


def test_linearize_at_a_closed_contact_names_it_unless_its_force_is_given():
    ss = hanging(1, 10, 5, lower=-1)
    with pytest.raises(ModelError, match=r"stop \(lower\) is closed.*resting contact"):
        ss.linearize({"x": -1})
    # with the force (m g - k = 5, from the equilibrium) it is the free-flight model
    name = force_name(ss, "stop (lower)")
    lin = ss.linearize({"x": -1}, params={name: 5})
    assert lin.A == sp.Matrix([[0, 1], [-5, 0]])
    with pytest.raises(ModelError, match="pulls"):
        ss.linearize({"x": -1}, params={name: -5})
    # a force that does not balance the point: not an equilibrium of the free flight
    with pytest.raises(EquilibriumError, match="not an equilibrium"):
        ss.linearize({"x": -1}, params={name: 4})


def test_linearize_inside_a_stop_is_an_error_naming_it():
    with pytest.raises(ModelError, match=r"stop \(lower\) is -1, below 0"):
        hanging(1, 10, 5, lower=-1).linearize({"x": -2})


def test_linearize_where_the_symbols_do_not_decide_the_gap_is_an_error():
    m, g, k = ds.parameters("m g k")
    with pytest.raises(ModelError, match="depends on the symbols"):
        hanging(m, g, k, lower=-1).linearize({"x": -m * g / k})


def test_linearize_a_ball_in_free_flight_is_not_an_equilibrium_but_has_an_affine_model():
    # above the floor the force is 0: h'' = -g, so f0 = (0, -g), A = [[0, 1], [0, 0]]
    m, g = ds.parameters("m g")
    ss = ball(m, g, 0)
    with pytest.raises(EquilibriumError, match="not an equilibrium"):
        ss.linearize({"h": 1})
    lin = ss.linearize({"h": 1}, affine=True)
    assert lin.A == sp.Matrix([[0, 1], [0, 0]])
    assert same(lin.f0[1], -g) and lin.f0[0] == 0


def test_a_mass_clamped_between_two_stops_has_statically_indeterminate_forces():
    # lower = upper = 0: both closed, x = 0 and lambda_l - lambda_u = m g = 10 leave one
    # force free: (10 + lambda_u, lambda_u) for any lambda_u >= 0. The general form is
    # reported (not only lambda_u = 0, one member of it)
    net = ds.Network("clamp")
    net.add(ds.Mass(1, "x", gravity=-10), ds.Stop("x", lower=0, upper=0, name="clamp"))
    ss = net.state_space()
    eq = ss.equilibria()
    x = ds.coordinates("x")
    assert len(eq) == 1 and eq[0][x] == 0
    low, up = eq.contacts[0]
    assert low.closed and up.closed
    assert same(low.force - up.force, 10) and up.force == up.symbol
    assert "statically indeterminate" in eq.reason


def test_without_contacts_an_equation_free_of_the_states_is_a_condition_too():
    # m x'' = F: at rest only when F = 0 (then every x); SymPy's solve alone answered
    # "x free" for every F
    m = ds.parameters("m")
    F = ds.inputs("F")
    x = ds.coordinates("x")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F)], [x]).equations().state_space()
    eq = ss.equilibria()
    assert len(eq) == 1 and eq.free == [[x]] and eq.conditions == [[sp.Eq(F, 0)]]
    assert "(if F = 0)" in str(eq)
    assert len(ss.equilibria(inputs={F: 1})) == 0
    assert ss.equilibria(inputs={F: 0}).conditions == [[]]

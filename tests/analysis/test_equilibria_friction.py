"""Equilibria, trim and linearize of models with stick/slip friction (issue 8, item 5).

The friction laws are the agreed expressions (docs: the shared representation), written out
by hand: Stribeck  sign(v) (Fc + (Fs - Fc) exp(-(|v|/vs)^2)) + b v,  static + Coulomb
sign(v) Piecewise((Fs, Eq(v, 0)), (Fc, True)) + b v,  plain Coulomb  Fc sign(v) + b v.
At rest (v = 0) each can hold any force in [-Fs, Fs] (Filippov: sign(0) is the set
[-1, 1]), so a spring-mass m x'' = F - k x - friction(x') is at rest for every x with
|F - k x| <= Fs: the band [(F - Fs)/k, (F + Fs)/k]. Every expected value below is derived by
hand from that statement and compared exactly (SymPy differences that simplify to 0).
"""

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def stribeck(v, Fc, Fs, b, vs):
    return sp.sign(v) * (Fc + (Fs - Fc) * sp.exp(-(sp.Abs(v) / vs) ** 2)) + b * v


def static_coulomb(v, Fc, Fs, b):
    return sp.sign(v) * sp.Piecewise((Fs, sp.Eq(v, 0)), (Fc, True)) + b * v


def one_mass(law):
    """m x'' = F - k x - law(x') with symbolic parameters; law(v, Fc, Fs, b, vs)."""
    x = ds.coordinates("x")
    v = x.diff(t)
    m, k, Fc, Fs, b, vs = ds.parameters("m k Fc Fs b vs")
    F = ds.inputs("F")
    fr = law(v, Fc, Fs, b, vs)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F - k * x - fr)], [x]).equations().state_space()
    return ss, x, v, F, dict(m=m, k=k, Fc=Fc, Fs=Fs, b=b, vs=vs)


LAWS = {
    "stribeck": lambda v, Fc, Fs, b, vs: stribeck(v, Fc, Fs, b, vs),
    "static": lambda v, Fc, Fs, b, vs: static_coulomb(v, Fc, Fs, b),
}


def same(a, b) -> bool:
    return sp.simplify(a - b) == 0


def same_interval(got, lo, hi) -> bool:
    return isinstance(got, sp.Interval) and same(got.start, lo) and same(got.end, hi)


@pytest.mark.parametrize("law", sorted(LAWS))
def test_a_stuck_mass_rests_anywhere_in_the_band_of_static_friction(law):
    # F = 0: x' = 0 and |k x| <= Fs, i.e. x in [-Fs/k, Fs/k] (not the one point x = 0 that
    # sign(0) = 0 would give); the Stribeck exponential is 1 at rest, so its limit is Fs too
    ss, x, v, F, p = one_mass(LAWS[law])
    eq = ss.equilibria(inputs={F: 0})
    assert len(eq) == 1
    assert same_interval(eq[0][x], -p["Fs"] / p["k"], p["Fs"] / p["k"])
    assert eq[0][v] == 0
    assert eq.free == [[]]
    (held,) = eq.stuck[0]
    assert held.friction and held.surface == v
    # the friction force is Fs sign(x') = -k x: sign(x') = -k x / Fs
    assert same(held.value, -p["k"] * x / p["Fs"])
    shown = str(eq)
    assert "x in [-Fs/k, Fs/k]" in shown and "friction stuck: x' = 0" in shown


@pytest.mark.parametrize("law", sorted(LAWS))
def test_under_a_constant_force_the_band_is_shifted_by_f_over_k(law):
    # |F - k x| <= Fs  <=>  (F - Fs)/k <= x <= (F + Fs)/k, for every (symbolic) F
    ss, x, v, F, p = one_mass(LAWS[law])
    eq = ss.equilibria()
    assert len(eq) == 1
    assert same_interval(eq[0][x], (F - p["Fs"]) / p["k"], (F + p["Fs"]) / p["k"])
    assert eq[0][v] == 0
    assert same(eq.stuck[0][0].value, (F - p["k"] * x) / p["Fs"])
    assert eq.reason == ""  # the band exists for every F: nothing is uncertain


def test_numeric_parameters_give_a_band_in_floats():
    # k = 2, Fs = 1.5, F = 1: x in [(1 - 1.5)/2, (1 + 1.5)/2] = [-0.25, 1.25]
    ss, x, v, F, p = one_mass(LAWS["stribeck"])
    P = {p["m"]: 1.0, p["k"]: 2.0, p["Fc"]: 1.0, p["Fs"]: 1.5, p["b"]: 0.1, p["vs"]: 0.3}
    eq = ss.equilibria(inputs={F: 1}, params=P)
    band = eq[0][x]
    assert isinstance(band, sp.Interval)
    assert float(band.start) == pytest.approx(-0.25, abs=1e-15)
    assert float(band.end) == pytest.approx(1.25, abs=1e-15)


def test_plain_coulomb_friction_has_the_band_of_its_one_level():
    # Fc sign(v) + b v (Fs = Fc): x in [(F - Fc)/k, (F + Fc)/k]
    ss, x, v, F, p = one_mass(lambda v, Fc, Fs, b, vs: Fc * sp.sign(v) + b * v)
    eq = ss.equilibria()
    assert same_interval(eq[0][x], (F - p["Fc"]) / p["k"], (F + p["Fc"]) / p["k"])


def test_the_course_notes_law_has_the_band_of_k1_minus_k2():
    # (k1 - k2 exp(-k3 |v|)) sign(v) + b v holds k1 - k2 at rest: |k x| <= |k1 - k2|. The
    # sign of k1 - k2 is not known, so the ends are given as Min/Max; at numbers they are
    # -+|k1 - k2|/k
    x = ds.coordinates("x")
    v = x.diff(t)
    m, k, k1, k2, k3, b = ds.parameters("m k k1 k2 k3 b")
    fr = (k1 - k2 * sp.exp(-k3 * sp.Abs(v))) * sp.sign(v) + b * v
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - fr)], [x]).equations().state_space()
    band = ss.equilibria()[0][x]
    assert isinstance(band, sp.Interval)
    for n1, n2 in ((1, sp.Rational(3, 10)), (sp.Rational(3, 10), 1)):
        at = {k: 2, k1: n1, k2: n2}
        assert band.start.subs(at) == -abs(n1 - n2) / 2
        assert band.end.subs(at) == abs(n1 - n2) / 2


@pytest.mark.slow
def test_a_stiffening_spring_has_the_band_where_its_force_is_below_fs():
    # k x^3 + Fs sign(x') = 0 at rest: |k x^3| <= Fs, x in [-(Fs/k)^(1/3), (Fs/k)^(1/3)];
    # with k x + a x^3 at k = 2, a = 3, Fs = 5: |2 x + 3 x^3| <= 5 exactly for |x| <= 1
    x = ds.coordinates("x")
    v = x.diff(t)
    m, k, a, Fs = ds.parameters("m k a Fs")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x**3 - Fs * sp.sign(v))], [x]) \
        .equations().state_space()
    c = (Fs / k) ** sp.Rational(1, 3)
    assert same_interval(ss.equilibria()[0][x], -c, c)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - a * x**3 - Fs * sp.sign(v))], [x]) \
        .equations().state_space()
    assert same_interval(ss.equilibria(params={m: 1, k: 2, a: 3, Fs: 5})[0][x], -1, 1)
    # with symbolic k, a the ends are roots of a cubic SymPy does not order: refused
    with pytest.raises(ds.EquilibriumError, match="not one interval"):
        ss.equilibria()


@pytest.mark.parametrize("law", sorted(LAWS))
def test_a_mass_on_a_moving_belt_slips_and_has_one_equilibrium(law):
    # v_rel = x' - vb with vb > 0: at rest v_rel = -vb != 0, the contact slips with
    # sign(v_rel) = -1, and 0 = F - k x + (Fc + (Fs - Fc) exp(-(vb/vs)^2)) + b vb
    # (Stribeck) or F - k x + Fc + b vb (static + Coulomb: Fc off the surface)
    x = ds.coordinates("x")
    v = x.diff(t)
    m, k, Fc, Fs, b, vs, vb = ds.parameters("m k Fc Fs b vs vb")
    F = ds.inputs("F")
    fr = LAWS[law](v - vb, Fc, Fs, b, vs)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F - k * x - fr)], [x]).equations().state_space()
    eq = ss.equilibria()
    assert len(eq) == 1
    slip = Fc + (Fs - Fc) * sp.exp(-(vb / vs) ** 2) if law == "stribeck" else Fc
    assert same(eq[0][x], (F + slip + b * vb) / k)
    assert eq[0][v] == 0
    assert eq.stuck == [[]]
    # trim agrees at numbers (brentq on the hand-derived force balance)
    from scipy.optimize import brentq

    P = {m: 1.0, k: 2.0, Fc: 1.0, Fs: 1.5, b: 0.1, vs: 0.3, vb: 0.2}
    P = {s: val for s, val in P.items() if s in set(ss.contract.parameters)}
    op = ss.trim(fixed={F: 0.5}, guess={x: 0.0}, params=P)
    e = np.exp(-(0.2 / 0.3) ** 2) if law == "stribeck" else 0.0
    ref = brentq(lambda q: 0.5 - 2.0 * q + 1.0 + 0.5 * e + 0.1 * 0.2, -10, 10, xtol=1e-15)
    assert op.x0[x] == pytest.approx(ref, abs=1e-12)
    assert op.stuck == {}


def two_masses(coupling):
    """m1 x1'' = F - k1 x1 - f1(x1') + c, m2 x2'' = -k2 x2 - f2(x2') - c, with
    coupling force c (on mass 1, -c on mass 2)."""
    x1, x2 = ds.coordinates("x1 x2")
    v1, v2 = x1.diff(t), x2.diff(t)
    m1, m2, k1, k2, Fc1, Fs1, Fc2, Fs2, b = ds.parameters("m1 m2 k1 k2 Fc1 Fs1 Fc2 Fs2 b")
    F = ds.inputs("F")
    c = coupling(x1, x2, v1, v2)
    f1 = static_coulomb(v1, Fc1, Fs1, b)
    f2 = stribeck(v2, Fc2, Fs2, b, sp.Symbol("vs", positive=True))
    ss = ds.Newton([sp.Eq(m1 * x1.diff(t, 2), F - k1 * x1 - f1 + c),
                    sp.Eq(m2 * x2.diff(t, 2), -k2 * x2 - f2 - c)],
                   [x1, x2]).equations().state_space()
    return ss, (x1, x2, v1, v2), (k1, k2, Fs1, Fs2), F


def test_two_contacts_coupled_by_a_damper_rest_in_a_box():
    # the damper force d (x2' - x1') vanishes at rest: each mass has its own band,
    # x1 in [(F - Fs1)/k1, (F + Fs1)/k1], x2 in [-Fs2/k2, Fs2/k2]
    d = sp.Symbol("d", positive=True)
    ss, (x1, x2, v1, v2), (k1, k2, Fs1, Fs2), F = two_masses(
        lambda x1, x2, v1, v2: d * (v2 - v1))
    eq = ss.equilibria()
    assert len(eq) == 1
    assert same_interval(eq[0][x1], (F - Fs1) / k1, (F + Fs1) / k1)
    assert same_interval(eq[0][x2], -Fs2 / k2, Fs2 / k2)
    assert eq[0][v1] == 0 and eq[0][v2] == 0
    assert sorted(str(s.surface) for s in eq.stuck[0]) == sorted([str(v1), str(v2)])


@pytest.mark.slow
def test_two_contacts_coupled_by_a_spring_are_no_box_and_fail_closed():
    # with a spring c = K (x2 - x1) the set {k1 x1 - K (x2 - x1) = F - Fs1 mu1,
    # (k2 + K) x2 - K x1 = -Fs2 mu2} is a parallelogram in (x1, x2): not reportable as
    # an interval per state
    K = sp.Symbol("K", positive=True)
    ss, *_ = two_masses(lambda x1, x2, v1, v2: K * (x2 - x1))
    with pytest.raises(ds.EquilibriumError, match="not an interval in each state"):
        ss.equilibria()


def test_a_contact_between_two_masses_sticks_along_a_segment():
    # friction on v_rel = x1' - x2' between two grounded springs: at rest k1 x1 = -Fs mu,
    # k2 x2 = Fs mu, so x2 in [-Fs/k2, Fs/k2] and x1 = -k2 x2 / k1 (one state spans the
    # interval, the other follows it)
    x1, x2 = ds.coordinates("x1 x2")
    v1, v2 = x1.diff(t), x2.diff(t)
    m1, m2, k1, k2, Fc, Fs, b = ds.parameters("m1 m2 k1 k2 Fc Fs b")
    f = static_coulomb(v1 - v2, Fc, Fs, b)
    ss = ds.Newton([sp.Eq(m1 * x1.diff(t, 2), -k1 * x1 - f),
                    sp.Eq(m2 * x2.diff(t, 2), -k2 * x2 + f)], [x1, x2]).equations().state_space()
    eq = ss.equilibria()
    assert len(eq) == 1
    banded, other = (x1, x2) if isinstance(eq[0][x1], sp.Interval) else (x2, x1)
    kb, ko = (k1, k2) if banded == x1 else (k2, k1)
    assert same_interval(eq[0][banded], -Fs / kb, Fs / kb)
    assert same(eq[0][other], -kb * banded / ko)
    assert eq.stuck[0][0].friction and same(eq.stuck[0][0].surface, v1 - v2)
    # trim from off the segment ends on it: k1 x1 + k2 x2 = 0 with |k2 x2| <= Fs
    P = {m1: 1, m2: 1, k1: 2, k2: 3, Fc: 1, Fs: 1.5, b: 0.1}
    op = ss.trim(guess={x1: 0.2, x2: -0.1}, params=P)
    assert 2 * op.x0[x1] + 3 * op.x0[x2] == pytest.approx(0.0, abs=1e-12)
    assert abs(3 * op.x0[x2]) <= 1.5


def test_a_frictionless_mass_follows_the_stuck_one():
    # m2 x2'' = K (x1 - x2): at rest x2 = x1; m1 x1'' = -k1 x1 - K (x1 - x2) - f(x1') gives
    # k1 x1 = -Fs mu, so x1 in [-Fs/k1, Fs/k1] and x2 = x1 along the segment (reported
    # with either one spanning the interval and the other equal to it)
    x1, x2 = ds.coordinates("x1 x2")
    v1 = x1.diff(t)
    m1, m2, k1, K, Fc, Fs, b = ds.parameters("m1 m2 k1 K Fc Fs b")
    ss = ds.Newton([sp.Eq(m1 * x1.diff(t, 2), -k1 * x1 - K * (x1 - x2)
                          - static_coulomb(v1, Fc, Fs, b)),
                    sp.Eq(m2 * x2.diff(t, 2), K * (x1 - x2))],
                   [x1, x2]).equations().state_space()
    eq = ss.equilibria()
    assert len(eq) == 1
    banded, other = (x1, x2) if isinstance(eq[0][x1], sp.Interval) else (x2, x1)
    assert same_interval(eq[0][banded], -Fs / k1, Fs / k1)
    assert same(eq[0][other], banded)


def test_a_relay_holds_its_switching_point():
    # x' = -x + 2 sign(1 - x): both sides point at x = 1 (1 > 0 below, -3 < 0 above), and
    # 0 = -1 + 2 mu gives sign(1 - x) = 1/2 there; off the surface -x +- 2 = 0 has its
    # roots +-2 in the wrong regions
    z = sp.Symbol("z", real=True)
    eq = ds.StateSpace([-z + 2 * sp.sign(1 - z)], [z]).equilibria()
    assert [e[z] for e in eq] == [1]
    (held,) = eq.stuck[0]
    assert held.value == sp.Rational(1, 2) and not held.friction


def test_a_relay_written_with_heaviside_holds_its_switching_point():
    # x' = 2 - x - 4 H(x - 1): 1 > 0 below 1, -3 < 0 above; on x = 1, 1 - 4 H = 0 with H
    # in [0, 1] (Filippov; not H(0) = 1/2) gives H = 1/4. Off the surface 2 - x = 0 and
    # -2 - x = 0 have their roots in the wrong regions
    z = sp.Symbol("z", real=True)
    eq = ds.StateSpace([2 - z - 4 * sp.Heaviside(z - 1)], [z]).equilibria()
    assert [e[z] for e in eq] == [1]
    (held,) = eq.stuck[0]
    assert held.term == sp.Heaviside(z - 1) and held.value == sp.Rational(1, 4)
    assert "Heaviside(z - 1) = 1/4, in [0, 1]" in str(eq)


def test_a_sliding_equilibrium_exists_only_where_the_sign_fits_in_its_range():
    # x' = u - x - sign(x) on x = 0 needs sign(x) = u: an equilibrium for |u| <= 1 only;
    # for symbolic u it is kept, and reason says it depends on the symbols
    z = sp.Symbol("z", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([u - z - sp.sign(z)], [z], inputs=[u])
    assert [e[z] for e in ss.equilibria(inputs={u: 1})] == [0]
    assert [e[z] for e in ss.equilibria(inputs={u: sp.Rational(-1, 3)})] == [0]
    assert [e[z] for e in ss.equilibria(inputs={u: 3})] == [2]
    eq = ss.equilibria()
    assert sorted(map(str, (e[z] for e in eq))) == ["0", "u + 1", "u - 1"]
    assert "only for some values" in eq.reason


def test_smooth_models_are_unchanged():
    # viscous friction alone: the one point x = F/k, nothing held
    x = ds.coordinates("x")
    v = x.diff(t)
    m, k, b = ds.parameters("m k b")
    F = ds.inputs("F")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F - k * x - b * v)], [x]).equations().state_space()
    eq = ss.equilibria()
    assert [(e[x], e[v]) for e in eq] == [(F / k, 0)]
    assert eq.stuck == [[]]
    assert str(eq) == "1. x = F/k, x' = 0"


def test_a_sign_entering_non_affinely_fails_closed():
    # sign(w)^2 is 1 on both sides of w = 0 (its Filippov set is {1}), but sign -> mu in
    # [-1, 1] would give mu^2 in [0, 1]: refused, not reported
    y, w = sp.symbols("y w", real=True)
    ss = ds.StateSpace([w, -y - sp.sign(w) ** 2 + sp.sign(w)], [y, w])
    with pytest.raises(ds.EquilibriumError, match=r"not affine in the sign"):
        ss.equilibria()


def test_too_many_sign_terms_to_split_fail_closed():
    # seven surfaces: more cases than are split; solved whole, the held ones would be lost
    z = sp.Symbol("z", real=True)
    ss = ds.StateSpace([-z - sum(sp.sign(z - i) for i in range(7))], [z])
    with pytest.raises(ds.EquilibriumError, match="non-smooth terms"):
        ss.equilibria()


# -- trim ----------------------------------------------------------------------------------
NUM = {"m": 1.0, "k": 2.0, "Fc": 1.0, "Fs": 1.5, "b": 0.1, "vs": 0.3}


def numeric_one_mass(law):
    ss, x, v, F, p = one_mass(LAWS[law])
    used = set(ss.contract.parameters)  # the static law has no vs
    return ss, x, v, F, {p[n]: val for n, val in NUM.items() if p[n] in used}


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("x0", [-0.2, 0.0, 0.6, 1.2])
def test_trim_keeps_a_point_inside_the_band(law, x0):
    # F = 1, k = 2, Fs = 1.5: the band is [-0.25, 1.25]; each x0 in it is at rest with
    # sign(x') = (F - k x0)/Fs
    ss, x, v, F, P = numeric_one_mass(law)
    op = ss.trim(fixed={F: 1.0}, guess={x: x0}, params=P)
    assert op.x0[x] == x0 and op.x0[v] == 0.0
    assert op.residual <= 1e-12
    ((term, mu),) = op.stuck.items()
    assert term == sp.sign(v)
    assert mu == pytest.approx((1.0 - 2.0 * x0) / 1.5, abs=1e-12)
    assert "stuck on x' = 0" in str(op)


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("x0", [-3.0, 4.0])
def test_trim_from_outside_the_band_ends_inside_it(law, x0):
    # from outside [-0.25, 1.25] the point found lies in the band (at an edge, where the
    # friction is at its limit Fs: |mu| = 1 within the tolerance)
    ss, x, v, F, P = numeric_one_mass(law)
    op = ss.trim(fixed={F: 1.0}, guess={x: x0}, params=P)
    assert -0.25 - 1e-9 <= op.x0[x] <= 1.25 + 1e-9
    assert op.x0[v] == 0.0
    ((_, mu),) = op.stuck.items()
    assert abs(mu) <= 1.0
    assert 1.0 - 2.0 * op.x0[x] == pytest.approx(1.5 * mu, abs=1e-9)


def test_trim_solves_the_force_that_holds_a_stuck_position():
    # x = 0.9 held at rest: any F with |F - 2 * 0.9| <= 1.5 holds it; trim returns one of
    # them, and its sign value balances F - k x exactly
    ss, x, v, F, P = numeric_one_mass("static")
    op = ss.trim(fixed={x: 0.9, v: 0.0}, params=P)
    f = op.u0[F]
    assert 1.8 - 1.5 - 1e-9 <= f <= 1.8 + 1.5 + 1e-9
    ((_, mu),) = op.stuck.items()
    assert f - 1.8 == pytest.approx(1.5 * mu, abs=1e-9)


def test_trim_holds_two_contacts_coupled_by_a_spring():
    # the set is a parallelogram (equilibria refuses it), but each of its points is at rest:
    # from a guess inside it, trim keeps the guess, and the two signs balance the two rows
    # m1: F - k1 x1 + K (x2 - x1) = Fs1 mu1,  m2: -k2 x2 - K (x2 - x1) = Fs2 mu2
    K = sp.Symbol("K", positive=True)
    ss, (x1, x2, v1, v2), (k1, k2, Fs1, Fs2), F = two_masses(
        lambda x1, x2, v1, v2: K * (x2 - x1))
    P = {s: 1.0 for s in ss.contract.parameters} | {Fs1: 1.5, Fs2: 1.2}
    op = ss.trim(fixed={F: 0.5}, guess={x1: 0.3, x2: -0.2}, params=P)
    assert (op.x0[x1], op.x0[x2], op.x0[v1], op.x0[v2]) == (0.3, -0.2, 0.0, 0.0)
    mu1, mu2 = op.stuck[sp.sign(v1)], op.stuck[sp.sign(v2)]
    assert 1.5 * mu1 == pytest.approx(0.5 - 0.3 + (-0.2 - 0.3), abs=1e-12)
    assert 1.2 * mu2 == pytest.approx(0.2 - (-0.2 - 0.3), abs=1e-12)


# -- linearize -----------------------------------------------------------------------------
def test_linearize_on_the_stuck_surface_names_the_sign_term():
    ss, x, v, F, p = one_mass(LAWS["stribeck"])
    with pytest.raises(ds.ModelError, match=r"sign\(x'\) switches on x' = 0.*at_kink.*"
                                            r"friction contact is at rest"):
        ss.linearize(x0={x: 0, v: 0}, u0={F: 0})


def test_linearize_refuses_a_band_as_a_point():
    # equilibria gives x an Interval: a set of rest points, not one operating point
    ss, x, v, F, p = one_mass(LAWS["static"])
    eq = ss.equilibria(inputs={F: 0})
    with pytest.raises(ds.ModelError, match=r"x0 of x is the set .*band of rest points"):
        ss.linearize(x0=eq[0], u0={F: 0})


def test_linearize_beside_the_surface_uses_the_slipping_branch():
    # at x' = 1: d/dv [Fc + (Fs - Fc) exp(-(v/vs)^2) + b v] = b - 2 (Fs - Fc) exp(-1/vs^2)/vs^2
    # there, so A = [[0, 1], [-k/m, -(that)/m]] (the affine model: x' = 1 is no rest point)
    ss, x, v, F, p = one_mass(LAWS["stribeck"])
    m, k, Fc, Fs, b, vs = (p[n] for n in ("m", "k", "Fc", "Fs", "b", "vs"))
    lin = ss.linearize(x0={x: 0, v: 1}, u0={F: k}, affine=True)
    slope = b - 2 * (Fs - Fc) * sp.exp(-1 / vs**2) / vs**2
    assert sp.simplify(lin.A - sp.Matrix([[0, 1], [-k / m, -slope / m]])) == sp.zeros(2, 2)


def test_trim_refuses_a_root_that_is_one_only_by_the_sign_of_a_rounding_error():
    """v' = [1 if v >= 0 else 0] + v/1000 has no equilibrium: left of v = 0 the rate is
    v/1000, which vanishes only at v = 0, where the law is 1. Least squares from v = -1
    walks to v = -2e-30 and calls it a root; trim refuses it by name, with the point and the
    surface (it raised a TypeError from inside the message before)."""
    v, y = sp.symbols("v y", real=True)
    ss = ds.StateSpace([sp.Piecewise((0, v < 0), (1, True)) + v / 1000, -y], [v, y])
    with pytest.raises(ds.EquilibriumError, match=r"the point found \(v = .*, y = 0\) lies "
                       r"within rounding of a switching surface \(Piecewise"):
        ss.trim(guess={v: -1.0, y: 0.0})

"""same_dynamics with non-smooth terms: agreement at random points proves identity only for
analytic expressions, so a difference beyond a switching surface must be found (or the
identity proved symbolically), else the check says it cannot decide."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds

t = ds.t


@pytest.fixture
def spring():
    x = ds.coordinates("x")
    m, k, c = ds.parameters("m k c")
    v = x.diff(t)
    plain = ds.Lagrangian(T=m * v**2 / 2, V=k * x**2 / 2).equations()
    return x, v, m, k, c, plain


@pytest.mark.parametrize("stop", [1, 3, 8, 100])
def test_a_bump_stop_beyond_the_random_points_is_a_different_model(spring, stop):
    # V + k Max(x - stop, 0)^2 adds the force -2 k (x - stop) for x > stop: the models differ
    # there (the random points lie in +-[0.2, 10], so x > 100 is never drawn)
    x, v, m, k, c, plain = spring
    bumped = ds.Lagrangian(T=m * v**2 / 2,
                           V=k * x**2 / 2 + k * sp.Max(x - stop, 0) ** 2).equations()
    assert plain.same_dynamics(bumped) is False
    assert bumped.same_dynamics(plain) is False


def test_a_far_piecewise_term_and_a_far_velocity_switch_are_differences(spring):
    x, v, m, k, c, plain = spring
    far = ds.Lagrangian(T=m * v**2 / 2,
                        V=k * x**2 / 2 + sp.Piecewise((0, x < 100), (x**2, True))).equations()
    assert plain.same_dynamics(far) is False
    # a damper that engages above v = 8
    fast = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - 5 * k * sp.Heaviside(v - 8) * v)],
                     [x]).equations()
    assert plain.same_dynamics(fast) is False


def test_the_same_friction_model_written_twice_is_the_same(spring):
    # Coulomb friction c sign(v): Lagrange's form and Newton's scaled by 2 have the same
    # state derivatives; their difference is exactly zero
    x, v, m, k, c, _ = spring
    lagrange = ds.Lagrangian(T=m * v**2 / 2, V=k * x**2 / 2, forces={x: -c * sp.sign(v)})\
        .equations()
    newton = ds.Newton([sp.Eq(2 * m * x.diff(t, 2), -2 * k * x - 2 * c * sp.sign(v))],
                       [x]).equations()
    assert sp.simplify(lagrange.accelerations()[x.diff(t, 2)]
                       - newton.accelerations()[x.diff(t, 2)]) == 0  # reference
    assert lagrange.same_dynamics(newton) is True
    # friction that vanishes for x < -50 (never sampled) is not the same
    gated = ds.Newton([sp.Eq(m * x.diff(t, 2),
                             -k * x - c * sp.sign(v) * sp.Heaviside(x + 50))], [x]).equations()
    assert lagrange.same_dynamics(gated) is False


def test_a_difference_only_where_two_surfaces_meet_is_inconclusive(spring):
    # the extra force acts only for x > 20 and v > 20 at once (beyond the random points):
    # no point moved across one surface at a time reaches it, and the difference is not
    # zero symbolically, so the check cannot decide and says so rather than answering True
    x, v, m, k, c, plain = spring
    corner = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - sp.Piecewise(
        (k, sp.And(x > 20, v > 20)), (0, True)))], [x]).equations()
    with pytest.raises(ds.ModelError, match="same_dynamics.*inconclusive.*non-smooth"):
        plain.same_dynamics(corner)


def test_smooth_models_keep_the_random_point_rule(spring):
    x, v, m, k, c, plain = spring
    doubled = ds.Lagrangian(T=m * v**2, V=k * x**2).equations()  # both scaled by 2
    assert plain.same_dynamics(doubled) is True
    stiffer = ds.Lagrangian(T=m * v**2 / 2, V=k * x**2).equations()
    assert plain.same_dynamics(stiffer) is False

"""Hamilton's equations (dynsim/describe/hamiltonian.py): the Legendre transform of a
Lagrangian gives the textbook H; the canonical equations move as Lagrange's do; Poisson
brackets find the conserved momenta; the true path makes the action stationary."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.describe.hamiltonian import poisson_bracket

t = ds.t


@pytest.fixture(scope="module")
def pendulum():
    th = ds.coordinates("theta")
    m, l, g, c = ds.parameters("m l g c")
    tau = ds.inputs("tau")
    w = th.diff(t)
    L = ds.Lagrangian(T=m * l**2 * w**2 / 2, V=-m * g * l * sp.cos(th), D=c * w**2 / 2,
                      forces={th: tau})
    return L, th, (m, l, g, c), tau


def test_the_pendulum_hamiltonian_and_its_canonical_equations(pendulum):
    """H = p^2/(2 m l^2) - m g l cos(theta); theta' = p/(m l^2), p' = -m g l sin(theta) -
    c p/(m l^2) + tau: the damping enters as a force in (q, p)."""
    L, th, (m, l, g, c), tau = pendulum
    H = L.hamiltonian()
    p = H.momenta[0]
    assert sp.simplify(H.H - (p**2 / (2 * m * l**2) - m * g * l * sp.cos(th))) == 0
    dq, dp = H.rates()
    assert sp.simplify(dq - p / (m * l**2)) == 0
    assert sp.simplify(dp - (-m * g * l * sp.sin(th) - c * p / (m * l**2) + tau)) == 0
    assert sp.simplify(H.velocities[th.diff(t)] - p / (m * l**2)) == 0


@pytest.mark.slow
def test_the_canonical_state_space_moves_as_lagranges(pendulum):
    """(theta, p) from p0 = m l^2 theta'0 follows the Lagrangian model's theta(t)."""
    L, th, (m, l, g, c), tau = pendulum
    vals = {m: 1.2, l: 0.7, g: 9.81, c: 0.1}
    te = np.linspace(0, 5, 51)
    lag = L.equations().state_space().simulate(
        5.0, x0={th: 1.0, "theta_dot": 0.5}, inputs={tau: 0.2}, params=vals, t_eval=te,
        rtol=1e-11, atol=1e-12)
    H = L.hamiltonian()
    ham = H.state_space().simulate(
        5.0, x0={th: 1.0, H.momenta[0]: 1.2 * 0.7**2 * 0.5}, inputs={tau: 0.2}, params=vals,
        t_eval=te, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(ham["theta"], lag["theta"], atol=1e-8)
    np.testing.assert_allclose(ham["p_theta"], 1.2 * 0.7**2 * lag["theta_dot"], atol=1e-8)


def test_a_magnetic_lagrangian_gives_the_kinetic_momentum_hamiltonian():
    """L = m v^2/2 + (q B/2)(x y' - y x'): p = m v + q A, H = |p - q A|^2 / (2 m) with
    A = (-B y/2, B x/2): the linear term b(q) of the momenta."""
    x, y = ds.coordinates("x y")
    m, B, q = ds.parameters("m B q")
    L = ds.Lagrangian(T=m * (x.diff(t)**2 + y.diff(t)**2) / 2
                      + q * B / 2 * (x * y.diff(t) - y * x.diff(t)), coordinates=[x, y])
    H = L.hamiltonian()
    px, py = H.momenta
    expected = ((px + q * B * y / 2)**2 + (py - q * B * x / 2)**2) / (2 * m)
    assert sp.simplify(H.H - expected) == 0


def test_poisson_brackets_find_the_conserved_momentum_of_a_central_force():
    """Kepler in polar coordinates: p_phi is conserved ({p_phi, H} = 0), p_r is not, H is;
    and the canonical brackets {q_i, p_j} = delta_ij."""
    r, ph = ds.coordinates("r phi")
    m, k = ds.parameters("m k")
    L = ds.Lagrangian(T=m * (r.diff(t)**2 + r**2 * ph.diff(t)**2) / 2, V=-k / r,
                      coordinates=[r, ph])
    H = L.hamiltonian()
    pr, pph = H.momenta
    assert H.is_conserved(pph) and H.is_conserved(H.H) and not H.is_conserved(pr)
    assert sp.simplify(H.rate_of(pr) - (pph**2 / (m * r**3) - k / r**2)) == 0
    qs, ps = [r, ph], [pr, pph]
    for i in range(2):
        for j in range(2):
            assert poisson_bracket(qs[i], ps[j], qs, ps) == (1 if i == j else 0)


def test_damping_makes_the_energy_decay_at_the_dissipation_rate(pendulum):
    """dH/dt = -c theta'^2 - ... with tau = 0: the rate of H is -2 D at q'(q, p)."""
    L, th, (m, l, g, c), tau = pendulum
    H = L.hamiltonian()
    p = H.momenta[0]
    rate = H.rate_of(H.H).subs(tau, 0)
    assert sp.simplify(rate + c * (p / (m * l**2))**2) == 0
    assert not H.is_conserved(H.H)


@pytest.mark.slow
def test_the_true_path_makes_the_action_stationary():
    """Harmonic oscillator over a quarter period, paths with the same end points x(0) = 1,
    x(pi/(2 w)) = 0: dS/de at e = 0 is 0 for the motion cos(w t) and -w/2 for a straight
    line (Hamilton's principle), exactly; and the action of a simulated run by Simpson's
    rule equals the exact one."""
    x = ds.coordinates("x")
    w = ds.parameters("omega")
    L = ds.Lagrangian(T=x.diff(t)**2 / 2, V=w**2 * x**2 / 2)
    e = sp.Symbol("e")
    T1 = sp.pi / (2 * w)
    bump = e * sp.sin(2 * w * t)  # zero at both ends
    true = L.action({x: sp.cos(w * t) + bump}, (0, T1))
    line = L.action({x: 1 - 2 * w * t / sp.pi + bump}, (0, T1))
    assert sp.simplify(sp.diff(true, e).subs(e, 0)) == 0
    assert sp.simplify(sp.diff(line, e).subs(e, 0) + w / 2) == 0
    exact = float(L.action({x: sp.cos(w * t)}, (0, 3.0), params={w: 1.3}))
    run = L.equations().state_space().simulate(
        3.0, x0={x: 1.0, "x_dot": 0.0}, params={w: 1.3}, t_eval=np.linspace(0, 3, 2001),
        rtol=1e-12, atol=1e-12)
    assert L.action(run, (0, 3.0), params={w: 1.3}) == pytest.approx(exact, abs=1e-9)


def test_bad_hamiltonians_are_named():
    q, p = ds.coordinates("q p")
    m = ds.parameters("m")
    with pytest.raises(ModelError, match="holds the velocity"):
        ds.Hamiltonian(p * q.diff(t), [q], [p])
    with pytest.raises(ModelError, match="one momentum per coordinate"):
        ds.Hamiltonian(p**2, [q], [])
    with pytest.raises(ModelError, match="not a function of time"):
        ds.Hamiltonian(p**2, [q], [sp.Symbol("p")])
    x = ds.coordinates("xr")
    c0 = ds.parameters("c0")
    rel = ds.Lagrangian(T=-m * c0**2 * sp.sqrt(1 - x.diff(t)**2 / c0**2) + m * c0**2)
    with pytest.raises(ModelError, match="not linear in the velocities"):
        rel.hamiltonian()


@pytest.mark.slow
def test_the_double_pendulum_hamiltonian_moves_as_its_lagrangian():
    """A coupled mass matrix (M^-1 by its adjugate, no simplification: this took minutes
    with SymPy's simplify): the canonical model from p0 = M(q0) q0' follows Lagrange's."""
    from dynsim.examples import n_link_pendulum
    ex = n_link_pendulum(2)
    H = ex.model.hamiltonian()
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    q0, qd0 = [0.4, -0.2], [0.1, 0.3]
    L = ex.model.T - ex.model.V
    at = {**{q.diff(t): v for q, v in zip(ex.q, qd0)}, **dict(zip(ex.q, q0)), **vals}
    p0 = [float(sp.diff(L, q.diff(t)).subs(at)) for q in ex.q]
    te = np.linspace(0, 3, 31)
    lag = ex.model.equations().state_space().simulate(
        3.0, x0={**dict(zip(ex.q, q0)), "q0_dot": qd0[0], "q1_dot": qd0[1]}, params=vals,
        t_eval=te, rtol=1e-11, atol=1e-12)
    ham = H.state_space().simulate(3.0, x0={**dict(zip(ex.q, q0)), **dict(zip(H.momenta, p0))},
                                   params=vals, t_eval=te, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(ham["q1"], lag["q1"], atol=1e-8)


_NONFINITE = st.sampled_from([sp.nan, sp.oo, -sp.oo, sp.zoo])


@settings(max_examples=20, deadline=None)
@given(bad=_NONFINITE, where=st.sampled_from(["kinetic", "potential"]))
def test_a_nonfinite_coefficient_in_h_is_refused_by_name(bad, where):
    """Review F-3 (R_HM03): H = nan p^2/2 + q^2/2 folds to H = nan, whose derivatives are
    0, a model without motion that simulated with status ok. Any NaN or infinity in H is
    refused, naming H, as the Lagrangian path refuses it in T and V."""
    q, p = ds.coordinates("q p")
    H = bad * p**2 / 2 + q**2 / 2 if where == "kinetic" else p**2 / 2 + bad * q**2 / 2
    with pytest.raises(ModelError, match=r"Hamiltonian: H .*(NaN|infinit)"):
        ds.Hamiltonian(H, [q], [p])


def test_a_nonfinite_generalized_force_is_refused_by_name():
    """A force Q = oo p on q would enter p' as it is: refused naming the coordinate."""
    q, p = ds.coordinates("q p")
    with pytest.raises(ModelError, match="force on q"):
        ds.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p], forces={q: sp.oo * p})


def test_the_reviewed_hamiltonian_without_nan_moves_as_cos():
    """The reference for R_HM03: H = p^2/2 + q^2/2 from q = 1 gives q(1) = cos 1."""
    q, p = ds.coordinates("q p")
    r = ds.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p]).state_space().simulate(
        1, x0={"q": 1, "p": 0}, rtol=1e-10, atol=1e-12)
    assert r["q"][-1] == pytest.approx(np.cos(1.0), abs=1e-8)

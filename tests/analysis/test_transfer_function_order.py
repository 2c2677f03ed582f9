"""Transfer functions of models with float entries are reduced exactly: an n-state model's
G(s) has a denominator of degree <= n whose roots are eigenvalues of A (the floats are read
as the exact binary rationals they are, so no rounding leaves spurious pole-zero pairs)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.analysis import LinearModel

t, s = ds.t, ds.s


def coeffs(poly_expr) -> np.ndarray:
    return np.array([float(c) for c in sp.Poly(poly_expr, s).all_coeffs()])


def poles_zeros(G):
    num, den = sp.fraction(sp.together(G))
    return np.roots(coeffs(den)), np.roots(coeffs(num)), coeffs(num), coeffs(den)


def at(G, w: float) -> complex:
    return complex(G.subs(s, sp.I * w).evalf())


def match(a, b, tol):
    """Every element of a paired with a distinct nearest element of b within tol."""
    a, b = list(np.asarray(a, complex)), list(np.asarray(b, complex))
    assert len(a) == len(b), (a, b)
    for z in a:
        k = int(np.argmin([abs(z - y) for y in b]))
        assert abs(z - b[k]) <= tol * max(1.0, abs(z)), (z, b)
        b.pop(k)


def two_mass():
    x1, x2 = ds.coordinates("x1 x2")
    m, k, c = ds.parameters("m k c")
    u = ds.inputs("u")
    e = ds.Newton([sp.Eq(m * x1.diff(t, 2), u - k * (x1 - x2)),
                   sp.Eq(m * x2.diff(t, 2), k * (x1 - x2) - k * x2 - c * x2.diff(t))],
                  [x1, x2]).equations()
    lin = e.state_space(outputs=[x1, x2]).linearize(x0={x1: 0, x2: 0})
    return lin.subs({m: 1.3, k: 2.7, c: 0.3}), u, x1, x2


def test_two_mass_float_model_has_the_fourth_order_denominator_of_its_four_states():
    """Masses 1.3 coupled by springs 2.7, the second damped by 0.3: the mode frequencies are
    not rational, and before the fix the rounded float arithmetic gave a degree-8
    denominator with poles 2e-8 +- 1.44j in the right half-plane. The poles must be the
    four (stable) eigenvalues of A, and G(jw) must equal the direct solve of
    (jwI - A) X = B at every frequency."""
    lin, u, x1, _ = two_mass()
    G = lin.transfer_function(input=u, output=x1)
    poles, zeros, num, den = poles_zeros(G)
    assert len(den) == 5 and den[0] == 1.0          # monic, degree 4
    match(poles, lin.eigenvalues(), 1e-10)
    assert np.all(poles.real < 0)
    # x1 is driven directly: relative degree 2, so two zeros (the absorber's anti-resonance
    # of the damped second mass: m s^2 + c s + 2k)
    match(zeros, np.roots([1.3, 0.3, 2 * 2.7]), 1e-10)
    w = np.array([0.0, 0.3, 0.89, 1.44, 2.33, 10.0])
    ref = lin.frequency_response(w, input=u, output=x1)
    got = np.array([at(G, wk) for wk in w])
    assert np.allclose(got, ref, rtol=1e-10, atol=0)


def test_two_mass_agrees_with_python_control_ss2tf_and_minreal():
    """python-control (an independent implementation) finds the same reduced G(s)."""
    control = pytest.importorskip("control")
    lin, u, x1, x2 = two_mass()
    sys = lin.to_control()
    for out in (x1, x2):
        i = list(lin.output_names).index(out.name)
        ref = control.minreal(control.ss2tf(sys[i, 0]), verbose=False)
        _, _, num, den = poles_zeros(lin.transfer_function(input=u, output=out))
        rden = np.ravel(ref.den[0][0])
        rnum, rden = np.ravel(ref.num[0][0]) / rden[0], rden / rden[0]
        # ss2tf computes in floats: leading numerator terms that are zero come out as
        # round-off (1e-16); drop them, as the exact computation does
        while len(rnum) > 1 and abs(rnum[0]) < 1e-12 * np.max(np.abs(rnum)):
            rnum = rnum[1:]
        assert np.allclose(den, rden, rtol=1e-10, atol=1e-12)
        assert np.allclose(num, rnum, rtol=1e-10, atol=1e-12)


def cart_pendulum(b):
    """Point mass m on a massless rod l hinged on a cart M (viscous friction b), angle theta
    from hanging down, force F on the cart; linearized upright (theta = pi), output theta."""
    x, th = ds.coordinates("x theta")
    M, m, l, g, B = ds.parameters("M m l g b")
    F = ds.inputs("F")
    xd, thd = x.diff(t), th.diff(t)
    T = (M + m) * xd**2 / 2 + m * l * xd * thd * sp.cos(th) + m * l**2 * thd**2 / 2
    V = -m * g * l * sp.cos(th)
    ss = ds.Lagrangian(T, V, forces={x: F - B * xd}).equations().state_space(outputs=[th])
    lin = ss.linearize(x0={x: 0, th: sp.pi})
    return lin, {M: 0.5, m: 0.2, l: 0.3, g: 9.81, B: b}, F, th


def test_cart_pendulum_upright_without_friction_matches_the_closed_form():
    """Without friction, (M+m) x'' - m l th'' = F, l th'' - x'' = g th (deviation from upright),
    so theta/F = 1/(M l) / (s^2 - (M+m) g / (M l)): the cart's double integrator (s^2) is
    not seen in theta and cancels exactly, leaving degree 2 of the 4 states."""
    lin, vals, F, th = cart_pendulum(0.0)
    G = lin.subs(vals).transfer_function(input=F, output=th)
    poles, _, num, den = poles_zeros(G)
    a = (0.5 + 0.2) * 9.81 / (0.5 * 0.3)
    assert len(den) == 3 and len(num) == 1
    assert np.allclose(den, [1.0, 0.0, -a], rtol=1e-12, atol=1e-12)
    assert np.isclose(abs(num[0]), 1 / (0.5 * 0.3), rtol=1e-12)
    match(poles, [np.sqrt(a), -np.sqrt(a)], 1e-12)


def test_cart_pendulum_upright_with_friction_equals_the_exact_rational_model():
    """With cart friction 0.1 the cart position (a pure integrator, s) still cancels from
    theta/F, leaving degree 3 (before the fix: degree 7 for 4 states, with terms like 1e-15
    s^2). Reference: the same model with the decimal values as exact rationals, reduced
    exactly by SymPy; the coefficients agree to 1e-10 (the float model's entries differ
    from the decimals by rounding only)."""
    lin, vals, F, th = cart_pendulum(0.1)
    G = lin.subs(vals).transfer_function(input=F, output=th)
    exact = lin.subs({k: sp.Rational(str(v)) for k, v in vals.items()})
    Ge = sp.cancel(exact.transfer_function(input=F, output=th))
    _, _, num, den = poles_zeros(G)
    enum, eden = sp.fraction(Ge)
    lc = sp.Poly(eden, s).LC()
    enum, eden = coeffs(sp.expand(enum / lc)), coeffs(sp.expand(eden / lc))
    assert len(den) == 4 == len(eden) and len(num) == len(enum)
    assert np.allclose(den, eden, rtol=1e-10, atol=1e-12)
    assert np.allclose(num, enum, rtol=1e-10, atol=1e-12)
    match(np.roots(den), [z for z in lin.subs(vals).eigenvalues() if abs(z) > 1e-9], 1e-9)


def test_random_stable_float_system_has_the_poles_of_python_control():
    """A generic (controllable, observable) 4-state SISO system with float entries: the
    denominator is the characteristic polynomial, its roots the eigenvalues (here also
    python-control's ss2tf poles), and G(jw) equals C (jwI - A)^-1 B + D."""
    control = pytest.importorskip("control")
    rng = np.random.default_rng(7)
    A = rng.normal(size=(4, 4))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(4)
    B, C, D = rng.normal(size=(4, 1)), rng.normal(size=(1, 4)), rng.normal(size=(1, 1))
    lin = LinearModel(sp.Matrix(A), sp.Matrix(B), sp.Matrix(C), sp.Matrix(D),
                      ("a", "b", "c", "d"), ("u",), ("y",), {}, {}, {})
    G = lin.transfer_function()
    poles, zeros, num, den = poles_zeros(G)
    assert len(den) == 5 and len(num) == 5
    ref = control.ss2tf(control.ss(A, B, C, D))
    match(poles, ref.poles(), 1e-8)
    match(poles, np.linalg.eigvals(A), 1e-10)
    match(zeros, ref.zeros(), 1e-8)
    for w in (0.0, 0.7, 3.0):
        direct = (C @ np.linalg.solve(1j * w * np.eye(4) - A, B) + D)[0, 0]
        assert abs(at(G, w) - direct) <= 1e-10 * abs(direct)


def test_float_mimo_matrix_and_uncontrollable_mode_cancel_exactly():
    """A mode the input does not drive cancels exactly: with A = diag(-0.5, -1.7) and only the
    first state driven, y = x1 + x2 gives 1/(s + 0.5) (degree 1, not 2); the second
    output x2 is identically zero. An exact rational model gives the same, factored."""
    A = sp.Matrix([[-0.5, 0.0], [0.0, -1.7]])
    B, C, D = sp.Matrix([1.0, 0.0]), sp.Matrix([[1.0, 1.0], [0.0, 1.0]]), sp.zeros(2, 1)
    lin = LinearModel(A, B, C, D, ("p", "q"), ("u",), ("y", "z"), {}, {}, {})
    G = lin.transfer_function()
    assert G.shape == (2, 1)
    assert sp.simplify(G[0, 0] - 1 / (s + 0.5)) == 0 and sp.fraction(G[0, 0])[1] == s + 0.5
    assert G[1, 0] == 0
    exact = LinearModel(A.applyfunc(sp.nsimplify), B.applyfunc(sp.nsimplify),
                        C.applyfunc(sp.nsimplify), D, ("p", "q"), ("u",), ("y", "z"), {}, {},
                        {}).transfer_function(output="y")
    assert sp.simplify(exact - 1 / (s + sp.Rational(1, 2))) == 0


def near_cancelling_model():
    """A = diag(-1, -2), B = (1, 1), C = (1e-9, 1): G = 1e-9/(s+1) + 1/(s+2), whose zero
    -(1 + 2e-9)/(1 + 1e-9) = -1 - 1e-9 (to first order) lies 1e-9 from the pole -1."""
    return LinearModel(sp.Matrix([[-1.0, 0.0], [0.0, -2.0]]), sp.Matrix([1.0, 1.0]),
                       sp.Matrix([[1e-9, 1.0]]), sp.zeros(1, 1), ("p", "q"), ("u",), ("y",),
                       {}, {}, {})


def test_near_cancellation_is_kept_exactly_and_cancelled_only_with_tol():
    """The pole -1 and the zero near -1 - 1e-9 are distinct, so the exact reduction keeps
    both (degree 2). With tol=1e-6 they cancel, leaving (1 + 1e-9)/(s + 2) to first order
    (the residue of 1/(s+2) plus the small gain of the nearly cancelled pair), as
    python-control's minreal with the same tolerance does; tol=1e-12 keeps them."""
    lin = near_cancelling_model()
    _, zeros, _, den = poles_zeros(lin.transfer_function())
    assert len(den) == 3
    assert abs(zeros[0] + 1 + 1e-9) < 1e-15
    _, _, num, den = poles_zeros(lin.transfer_function(tol=1e-6))
    assert np.allclose(den, [1.0, 2.0], rtol=1e-12)
    assert np.allclose(num, [1.0 + 1e-9], rtol=1e-12)
    assert len(poles_zeros(lin.transfer_function(tol=1e-12))[3]) == 3
    control = pytest.importorskip("control")
    ref = control.minreal(control.ss2tf(lin.to_control()), tol=1e-6, verbose=False)
    rden = np.ravel(ref.den[0][0])
    assert np.allclose(rden / rden[0], den, rtol=1e-9)


@pytest.mark.parametrize("tol", [0, -1e-8, float("nan"), True, "1e-8"])
def test_tol_must_be_a_positive_number(tol):
    """tol is a relative distance: zero, negative, NaN, a bool or a string are refused by name."""
    with pytest.raises(ds.ModelError, match="tol"):
        near_cancelling_model().transfer_function(tol=tol)


def test_tol_on_a_symbolic_model_asks_for_numbers():
    """Cancelling by distance needs numeric roots: a symbolic model names its parameters."""
    x = ds.coordinates("x")
    k = ds.parameters("k")
    u = ds.inputs("u")
    lin = ds.Newton([sp.Eq(x.diff(t, 2), u - k * x)], [x]).equations().state_space(
        outputs=[x]).linearize(x0={x: 0})
    with pytest.raises(ds.ParameterError, match="k"):
        lin.transfer_function(tol=1e-8)


def test_tol_cancels_a_nearly_unobservable_oscillator_as_a_conjugate_pair():
    """Two damped oscillators driven in parallel, the first seen with weight 1e-9:
    G = 1e-9/(s^2 + 0.2 s + 4) + 1/(s^2 + 0.4 s + 9). Its zeros lie ~1e-9 from the first
    oscillator's poles -0.1 +- j sqrt(3.99); tol=1e-6 cancels the conjugate pair together,
    leaving a real second-order G whose poles are the second oscillator's, gain ~1; the
    two-mass model (no near pair) is unchanged by tol to 1e-10."""
    A = sp.Matrix([[0, 1, 0, 0], [-4.0, -0.2, 0, 0], [0, 0, 0, 1], [0, 0, -9.0, -0.4]])
    lin = LinearModel(A, sp.Matrix([0, 1.0, 0, 1.0]), sp.Matrix([[1e-9, 0, 1.0, 0]]),
                      sp.zeros(1, 1), ("a", "b", "c", "d"), ("u",), ("y",), {}, {}, {})
    assert len(poles_zeros(lin.transfer_function())[3]) == 5
    poles, zeros, num, den = poles_zeros(lin.transfer_function(tol=1e-6))
    assert len(den) == 3 and len(num) == 1
    match(poles, np.roots([1, 0.4, 9.0]), 1e-8)
    assert np.isclose(num[0], 1.0, rtol=1e-8)
    two, u, x1, _ = two_mass()
    G0, G1 = two.transfer_function(input=u, output=x1), two.transfer_function(u, x1, tol=1e-8)
    for w in (0.0, 0.9, 2.3):
        assert abs(at(G1, w) - at(G0, w)) <= 1e-10 * abs(at(G0, w))

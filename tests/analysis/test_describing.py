"""Describing functions and harmonic-balance limit cycles (issue 8, item 5).

Each N(A) is checked against the first Fourier harmonic of the nonlinearity's steady output
to A sin(theta), computed independently: the relays' switching instants are found by
marching their switching rules along the sine (root finding, not the arcsin formulas) and
the harmonic integrals by SciPy quadrature. Predicted limit cycles are checked against
hand-derived harmonic balances and against an event-driven SciPy simulation of the loop
(the relay as a held mode flipped at its threshold crossings, solve_ivp at rtol 1e-10).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad, solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

import dynsim as ds
from dynsim.analysis.describing import (
    CoulombFriction,
    DeadZone,
    DeadZoneRelay,
    Quantizer,
    Relay,
    Saturation,
)

s = ds.s
PI = math.pi

# -- independent references ------------------------------------------------------------------
# A nonlinearity with memory is a set of modes, an output law per mode (a function of the
# mode and the input x) and switching rules (mode, threshold, direction, new mode): the mode
# changes when x reaches the threshold moving in that direction.


def relay_rules(high, low, on, off):
    return {"hi": lambda x: high, "lo": lambda x: low}, \
        [("lo", on, +1, "hi"), ("hi", off, -1, "lo")], "lo"


def dz_relay_rules(D, on, off):
    out = {"p": lambda x: D, "z": lambda x: 0.0, "n": lambda x: -D}
    rules = [("z", on, +1, "p"), ("p", off, -1, "z"), ("z", -on, -1, "n"), ("n", -off, +1, "z")]
    return out, rules, "n"


def saturation_rules(a):
    out = {"lin": lambda x: x, "hi": lambda x: a, "lo": lambda x: -a}
    rules = [("lin", a, +1, "hi"), ("hi", a, -1, "lin"), ("lin", -a, -1, "lo"),
             ("lo", -a, +1, "lin")]
    return out, rules, "lin"


def harmonic_of_rules(A, rules_spec):
    """First harmonic (b1 + j a1)/A of the steady output of a mode machine to A sin(theta):
    march two periods over the monotone halves (rising on [-pi/2, pi/2], falling on
    [pi/2, 3 pi/2]), locating each switch by brentq on A sin(theta) - threshold, and
    integrate the output of the second period by quad segment by segment."""
    out, rules, mode = rules_spec
    segments = []
    for period in range(2):
        for lo_, hi_, direction in ((-PI / 2, PI / 2, +1), (PI / 2, 3 * PI / 2, -1)):
            th = lo_
            while True:
                best = None
                for m, thr, d, new in rules:
                    if m != mode or d != direction:
                        continue
                    def f(z, thr=thr, direction=direction):
                        return direction * (A * math.sin(z) - thr)
                    if f(th) >= 0:
                        cand = th
                    elif f(hi_) >= 0:
                        cand = brentq(f, th, hi_, xtol=1e-15, rtol=1e-15)
                    else:
                        continue
                    if best is None or cand < best[0]:
                        best = (cand, new)
                if best is None:
                    if period == 1:
                        segments.append((th, hi_, mode))
                    break
                if period == 1 and best[0] > th:
                    segments.append((th, best[0], mode))
                th, mode = best
    b1 = a1 = 0.0
    for t0, t1, m in segments:
        b1 += quad(lambda z, g=out[m]: g(A * math.sin(z)) * math.sin(z), t0, t1,
                   epsabs=1e-14, epsrel=1e-12, limit=200)[0] / PI
        a1 += quad(lambda z, g=out[m]: g(A * math.sin(z)) * math.cos(z), t0, t1,
                   epsabs=1e-14, epsrel=1e-12, limit=200)[0] / PI
    return complex(b1, a1) / A


def harmonic_memoryless(f, A, breaks=()):
    """(b1 + j a1)/A of y = f(A sin theta) by quad over [0, 2 pi], split at the angles
    where A sin(theta) meets a break point of f (quad converges fast between kinks)."""
    pts = sorted({z for b in breaks if abs(b) < A
                  for z in (math.asin(b / A) % (2 * PI), (PI - math.asin(b / A)) % (2 * PI))})
    edges = [0.0, *pts, 2 * PI]
    b1 = a1 = 0.0
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        b1 += quad(lambda z: f(A * math.sin(z)) * math.sin(z), t0, t1, epsabs=1e-13 * A,
                   epsrel=1e-12, limit=200)[0] / PI
        a1 += quad(lambda z: f(A * math.sin(z)) * math.cos(z), t0, t1, epsabs=1e-13 * A,
                   epsrel=1e-12, limit=200)[0] / PI
    return complex(b1, a1) / A


def close(a, b, tol=1e-11):
    return abs(a - b) <= tol * max(1.0, abs(b))


# -- N(A) against the first harmonic -------------------------------------------------------

AMPS = [0.37, 1.0, 2.5, 11.0]


@pytest.mark.parametrize("A", AMPS)
@pytest.mark.parametrize("high, low, on, off", [
    (1.0, -1.0, 0.0, 0.0),       # ideal relay
    (2.0, -2.0, 0.3, -0.3),      # symmetric hysteresis
    (1.5, -0.5, 0.2, -0.1),      # asymmetric levels and thresholds (ds.relay's general form)
    (1.0, 0.0, 0.3, 0.1),        # on/off both positive
])
def test_relay_N_is_the_first_harmonic(A, high, low, on, off):
    """N(A) of the two-level relay equals the first Fourier harmonic of its steady output."""
    N = ds.describing_function("relay", A, high=high, low=low, on=on, off=off)
    ref = harmonic_of_rules(A, relay_rules(high, low, on, off))
    assert close(N, ref), (N, ref)


@pytest.mark.parametrize("A", AMPS)
def test_symmetric_relay_forms_agree_and_match_closed_form(A):
    """Relay(D, hysteresis=h) is N = 4D/(pi A) (sqrt(1 - (h/A)^2) - j h/A) (Slotine & Li)."""
    D, h = 1.7, 0.3
    N = ds.describing_function("relay", A, D=D, hysteresis=h)
    if A > h:
        assert close(N, 4 * D / (PI * A) * (math.sqrt(1 - (h / A) ** 2) - 1j * h / A))
    assert close(N, harmonic_of_rules(A, relay_rules(D, -D, h, -h)))


@pytest.mark.parametrize("A", AMPS)
@pytest.mark.parametrize("on, off", [(0.3, 0.3), (0.3, 0.1), (0.3, 0.0)])
def test_dead_zone_relay_N_is_the_first_harmonic(A, on, off):
    """Three-level relay (dead zone, optional hysteresis): N(A) equals the first harmonic."""
    D = 1.3
    N = ds.describing_function("relay_dead_zone", A, D=D, on=on, off=off)
    assert close(N, harmonic_of_rules(A, dz_relay_rules(D, on, off)))


@pytest.mark.parametrize("A", AMPS)
@pytest.mark.parametrize("limit, slope", [(0.5, 1.0), (0.8, 2.5)])
def test_saturation_N_is_the_first_harmonic(A, limit, slope):
    """Saturation y = clip(slope x, +-limit): N(A) equals the first harmonic (quadrature)."""
    N = ds.describing_function("saturation", A, limit=limit, slope=slope)
    d = limit / slope
    ref = harmonic_memoryless(lambda x: float(np.clip(slope * x, -limit, limit)), A, (d, -d))
    assert close(N, ref)


@pytest.mark.parametrize("A", AMPS)
@pytest.mark.parametrize("delta, slope", [(0.5, 1.0), (0.2, 3.0)])
def test_dead_zone_N_is_the_first_harmonic(A, delta, slope):
    """Dead zone y = slope (x - delta sign x) outside |x| <= delta: N(A) equals the harmonic."""
    N = ds.describing_function("dead_zone", A, delta=delta, slope=slope)
    ref = harmonic_memoryless(
        lambda x: slope * (x - math.copysign(delta, x)) if abs(x) > delta else 0.0, A,
        (delta, -delta))
    assert close(N, ref)


@pytest.mark.parametrize("A", AMPS)
def test_coulomb_friction_N_is_the_first_harmonic(A):
    """F = Fc sign(v) + b v as a relay in the velocity: N(A) = 4 Fc/(pi A) + b."""
    Fc, b = 0.8, 0.25
    N = ds.describing_function("coulomb_friction", A, Fc=Fc, viscous=b)
    ref = harmonic_memoryless(lambda v: Fc * np.sign(v) + b * v, A, (0.0,))
    assert close(N, ref)


@pytest.mark.parametrize("A", [0.3, 0.7, 1.9, 4.26, 9.5])
def test_quantizer_N_is_the_first_harmonic(A):
    """Mid-tread quantizer q round(x/q): N(A) equals the first harmonic (quadrature)."""
    q = 0.5
    N = ds.describing_function("quantizer", A, step=q)
    thresholds = [(i - 0.5) * q for i in range(1, 40)]
    ref = harmonic_memoryless(
        lambda x: math.copysign(q * math.floor(abs(x) / q + 0.5), x), A,
        thresholds + [-c for c in thresholds])
    assert close(N, ref)


def test_below_the_thresholds_nothing_switches():
    """A sine that never reaches a threshold leaves the relay's output constant: N = 0; a
    saturation not reached is linear: N = slope; an unreached dead zone gives 0."""
    assert ds.describing_function("relay", 0.2, D=1, hysteresis=0.3) == 0
    assert ds.describing_function("relay_dead_zone", 0.2, D=1, on=0.3) == 0
    assert ds.describing_function("saturation", 0.2, limit=0.5, slope=2.0) == 2.0
    assert ds.describing_function("dead_zone", 0.2, delta=0.3) == 0
    assert ds.describing_function("quantizer", 0.2, step=0.5) == 0


def test_array_amplitudes_and_objects():
    """An array of amplitudes gives an array; a Nonlinearity object is accepted as kind."""
    A = np.array([0.5, 1.0, 2.0])
    N = ds.describing_function(Relay(2.0), A)
    assert N.shape == (3,) and np.allclose(N, 8 / (PI * A), rtol=1e-15, atol=0)
    for nl in (DeadZoneRelay(1, on=0.1), Saturation(1.0), DeadZone(0.1), CoulombFriction(1.0),
               Quantizer(0.1)):
        assert ds.describing_function(nl, 1.3) == nl.N(1.3)


# -- limit cycles: hand-derived balances ------------------------------------------------------

def third_order(K):
    return K / (s * (s + 1) * (s + 2))


def test_relay_on_third_order_plant():
    """G = K/(s (s+1)(s+2)): G(j w) = K/(-3 w^2 + j w (2 - w^2)) is real at w = sqrt(2),
    G = -K/6; the ideal relay's N = 4D/(pi A) = 6/K gives A = 4 D K/(6 pi). The relay's
    critical locus -pi A/(4D) runs left while G crosses the axis upward: stable (Loeb)."""
    K, D = 3.0, 1.5
    res = ds.limit_cycles(third_order(K), "relay", D=D)
    assert len(res) == 1
    c = res[0]
    assert abs(c.omega - math.sqrt(2)) < 1e-13
    assert abs(c.amplitude - 4 * D * K / (6 * PI)) < 1e-13
    assert abs(c.period - 2 * PI / math.sqrt(2)) < 1e-12
    assert c.stable is True
    assert close(c.G, -K / 6, 1e-13)


def test_relay_with_hysteresis_on_a_second_order_plant():
    """G = K/(s (s+1)) = -K/(w^2+1) - j K/(w (w^2+1)); the symmetric hysteretic relay's
    locus has Im = -pi h/(4D), so w^3 + w = 4 D K/(pi h) and
    A = sqrt(h^2 + (4 D Re G/pi)^2)."""
    K, D, h = 2.0, 1.0, 0.1
    res = ds.limit_cycles(K / (s * (s + 1)), "relay", D=D, hysteresis=h)
    roots = np.roots([1, 0, 1, -4 * D * K / (PI * h)])
    w = float(roots[np.argmin(abs(roots.imag))].real)
    A = math.hypot(h, 4 * D * (-K / (w * w + 1)) / PI)
    assert len(res) == 1 and res[0].stable is True
    assert abs(res[0].omega - w) < 1e-12 * w and abs(res[0].amplitude - A) < 1e-12


def test_relay_with_hysteresis_on_an_integrator():
    """G = K/s = -j K/w lies on the imaginary axis, so it meets the locus
    -(pi/(4D))(sqrt(A^2 - h^2) + j h) only at its end A = h, where K/w = pi h/(4D):
    w = 4 D K/(pi h)."""
    K, D, h = 2.0, 0.5, 0.2
    res = ds.limit_cycles(K / s, "relay", D=D, hysteresis=h)
    assert len(res) == 1 and res[0].stable is True
    assert abs(res[0].amplitude - h) < 1e-14
    assert abs(res[0].omega - 4 * D * K / (PI * h)) < 1e-12 * res[0].omega


def test_saturation_limit_cycle_of_an_unstable_linear_loop():
    """K/(s(s+1)(s+2)) with K = 20 > 6 is unstable in closed loop with gain 1; saturation
    lowers the gain until N(A) = 6/K at w = sqrt(2): one stable cycle (N falls with A).
    The amplitude is checked through the quadrature harmonic at it."""
    K, a = 20.0, 0.7
    res = ds.limit_cycles(third_order(K), "saturation", limit=a)
    assert len(res) == 1 and res[0].stable is True
    c = res[0]
    assert abs(c.omega - math.sqrt(2)) < 1e-13
    N_ref = harmonic_memoryless(lambda x: float(np.clip(x, -a, a)), c.amplitude, (a, -a))
    assert close(N_ref, 6 / K, 1e-11)


def test_dead_zone_relay_gives_an_unstable_and_a_stable_cycle():
    """The relay with dead zone has N(A) = 4D/(pi A) sqrt(1 - (d/A)^2), rising then
    falling: N = 6/K has two roots, u = (d/A)^2 = (1 +- sqrt(1 - 4 c^2))/2 with
    c = pi d (6/K)/(4D); the smaller amplitude is unstable, the larger stable."""
    K, D, d = 1.0, 1.0, 0.05
    res = ds.limit_cycles(third_order(K), "relay_dead_zone", D=D, on=d)
    c = PI * d * (6 / K) / (4 * D)
    u = [(1 + math.sqrt(1 - 4 * c * c)) / 2, (1 - math.sqrt(1 - 4 * c * c)) / 2]
    assert [round(x.amplitude / (d / math.sqrt(ui)), 12) for x, ui in zip(res, u, strict=True)] \
        == [1.0, 1.0]
    assert [x.stable for x in res] == [False, True]
    for x in res:
        assert abs(x.omega - math.sqrt(2)) < 1e-13
        assert close(harmonic_of_rules(x.amplitude, dz_relay_rules(D, d, d)), 6 / K, 1e-10)


@pytest.mark.parametrize("off, count", [(0.03, 1), (0.049, 2)])
def test_dead_zone_relay_with_hysteresis_satisfies_the_balance(off, count):
    """With hysteresis the critical locus -1/N(A) starts at a finite point (A = on) in the
    third quadrant, so G = 1/(s(s+1)(s+2)) meets it once (off = 0.03) or twice (off = 0.049,
    nearly no hysteresis). The intersections are counted independently by scanning the
    locus in A (for each A the w with arg G(j w) = arg C(A), from
    arg G = -pi/2 - atan w - atan(w/2), then the sign of |G(j w)| - |C(A)|); each cycle
    returned satisfies G(j w) N(A) = -1 with N from the quadrature harmonic."""
    on = 0.05
    res = ds.limit_cycles(third_order(1.0), "relay_dead_zone", D=1.0, on=on, off=off)
    nl = DeadZoneRelay(1.0, on, off)

    def gap(A):
        C = -1 / nl.N(A)
        ph = math.atan2(C.imag, C.real)
        w = brentq(lambda w: -PI / 2 - math.atan(w) - math.atan(w / 2) - ph, 1e-9, 10,
                   xtol=1e-15)
        return 1 / (w * math.sqrt(1 + w * w) * math.sqrt(4 + w * w)) - abs(C)
    f = np.array([gap(A) for A in np.geomspace(on, 100 * on, 4001)])
    assert np.count_nonzero(np.diff(np.sign(f))) == count == len(res)
    # the small-amplitude branch of the locus is the unstable one (as without hysteresis)
    assert [x.stable for x in sorted(res, key=lambda c: c.amplitude)] == \
        ([True] if count == 1 else [False, True])
    for x in res:
        N_ref = harmonic_of_rules(x.amplitude, dz_relay_rules(1.0, on, off))
        G = 1 / (1j * x.omega * (1j * x.omega + 1) * (1j * x.omega + 2))
        assert abs(1 + G * N_ref) < 1e-10


@pytest.mark.parametrize("K", [12.0, 7.0, 6.5, 5.9])
def test_quantizer_cycles_are_all_found(K):
    """The quantizer's N(A) oscillates about 1, so N(A) = 6/K (at w = sqrt 2) has several
    roots, alternately unstable and stable (N rising through 6/K is unstable). Counted
    independently by the sign changes of N(A) - 6/K on a dense grid up to the bound
    |N - 1| <= 2 q/(pi A); each amplitude matches the quadrature harmonic."""
    q, t = 0.1, 6 / K
    res = ds.limit_cycles(third_order(K), "quantizer", step=q)
    A = np.geomspace(q / 2, 1.2 * 2 * q / (PI * abs(t - 1)), 20001)
    N = ds.describing_function("quantizer", A, step=q).real
    assert np.count_nonzero(np.diff(np.sign(N - t))) == len(res) > 0
    for x in res:
        assert abs(x.omega - math.sqrt(2)) < 1e-13
        dN = ds.describing_function("quantizer", x.amplitude * (1 + 1e-7), step=q).real - t
        assert x.stable is (dN < 0)
        ref = harmonic_memoryless(
            lambda z: math.copysign(q * math.floor(abs(z) / q + 0.5), z), x.amplitude,
            [(i - 0.5) * q * sg for i in range(1, 40) for sg in (1, -1)])
        assert close(ref, t, 1e-10)


def test_coulomb_friction_cycle():
    """G = K/(s+1)^3: (1 + j sqrt 3)^3 = -8, so G(j sqrt 3) = -K/8 and
    4 Fc/(pi A) + b = 8/K gives A = 4 Fc/(pi (8/K - b))."""
    K, Fc, b = 16.0, 0.3, 0.2
    res = ds.limit_cycles(K / (s + 1) ** 3, "coulomb_friction", Fc=Fc, viscous=b)
    assert len(res) == 1 and res[0].stable is True
    assert abs(res[0].omega - math.sqrt(3)) < 1e-13
    assert abs(res[0].amplitude - 4 * Fc / (PI * (8 / K - b))) < 1e-13


def test_float_coefficients():
    """Floats are read exactly: 0.5 K/(0.5 s^3 + 1.5 s^2 + s) is K/(s(s+1)(s+2)), and a
    common factor (s + 0.25) given in floats cancels exactly."""
    K = 3.0
    G = sp.Float(0.5) * K * (s + sp.Float(0.25)) / (
        (sp.Float(0.5) * s ** 3 + sp.Float(1.5) * s ** 2 + s) * (s + sp.Float(0.25)))
    (c,) = ds.limit_cycles(G, "relay", D=1.0)
    assert abs(c.omega - math.sqrt(2)) < 1e-13 and abs(c.amplitude - 4 * K / (6 * PI)) < 1e-13


@pytest.mark.parametrize("K", [3, 3.0])
def test_linear_model_gives_the_same_prediction(K):
    """A LinearModel of x''' + 3x'' + 2x' = K u, y = x is G = K/(s(s+1)(s+2)) (exact
    entries, or floats, whose transfer function has float coefficients)."""
    x1, x2, x3 = sp.symbols("x1 x2 x3")
    u = ds.inputs("u")
    lin = ds.StateSpace([x2, x3, -3 * x3 - 2 * x2 + K * u], [x1, x2, x3], inputs=[u],
                        outputs={"y": x1}).linearize()
    a = ds.limit_cycles(lin, "relay", D=1.0)[0]
    assert abs(a.omega - math.sqrt(2)) < 1e-13 and abs(a.amplitude - 4 * K / (6 * PI)) < 1e-13


# -- no cycle, and errors ---------------------------------------------------------------------

@pytest.mark.parametrize("G, kind, params, words", [
    (1 / (s + 1), "relay", {}, "never crosses the negative real axis"),
    (1 / (s + 1) ** 2, "relay", {"D": 2}, "never crosses"),
    (third_order(3.0), "saturation", {"limit": 1.0}, "outside the range of N"),
    (third_order(1.0), "relay_dead_zone", {"on": 1.0}, "outside the range of N"),
])
def test_no_crossing_is_an_empty_result_with_a_reason(G, kind, params, words):
    """A first- or second-order lag never reaches -180 degrees; K = 3 < 6 leaves the
    saturated loop's gain too low; a wide dead zone caps N below 6/K: no cycle predicted."""
    res = ds.limit_cycles(G, kind, **params)
    assert len(res) == 0 and not list(res)
    assert words in res.reason and "no limit cycle predicted" in str(res)


@pytest.mark.parametrize("call, words", [
    (lambda: ds.limit_cycles(third_order(1), "stribeck", Fs=1), "unknown nonlinearity"),
    (lambda: ds.describing_function("relay", 1.0, width=1), "unknown parameter(s) width"),
    (lambda: ds.describing_function("relay", -1.0), "must be positive"),
    (lambda: ds.describing_function("relay", 1.0, on=0.1, off=0.2), "off = 0.2 exceeds on"),
    (lambda: ds.describing_function("relay", 1.0, D=1, high=2), "not both"),
    (lambda: ds.limit_cycles(third_order(1), "relay", high=1, low=0), "not half-wave"),
    (lambda: ds.limit_cycles(third_order(sp.Symbol("K")), "relay"), "symbols other than"),
    (lambda: ds.limit_cycles(1 / sp.Symbol("s", real=True), "relay"), "not a new Symbol('s')"),
    (lambda: ds.limit_cycles(s ** 2 / (s + 1), "relay"), "improper"),
    (lambda: ds.limit_cycles(sp.exp(-s) / (s + 1), "relay"), "not a rational function"),
    (lambda: ds.limit_cycles(sp.Matrix([[1 / s, 1 / s]]), "relay"), "1x2 transfer matrix"),
    (lambda: ds.limit_cycles(1 / s ** 2, "relay"), "family of periodic orbits"),
    (lambda: ds.limit_cycles(sp.Integer(3), "relay"), "static gain"),
    (lambda: ds.limit_cycles(third_order(6), "quantizer", step=0.1), "infinitely many"),
    (lambda: ds.limit_cycles(third_order(6), "saturation", limit=1), "a continuum"),
])
def test_clear_errors(call, words):
    with pytest.raises(ds.ModelError) as err:
        call()
    assert words in str(err.value)


def test_mimo_linear_model_must_choose_an_entry():
    """A two-output model is not SISO: the error names its inputs and outputs; choosing
    output= makes it SISO."""
    x1, x2 = sp.symbols("x1 x2")
    u = ds.inputs("u")
    lin = ds.StateSpace([x2, -x2 + u], [x1, x2], inputs=[u]).linearize()
    with pytest.raises(ds.ModelError, match=r"not SISO .*output\(s\) \['x1', 'x2'\]"):
        ds.limit_cycles(lin, "relay")
    assert len(ds.limit_cycles(lin, "relay", output="x1")) == 0  # K/(s(s+1)): no crossing


# -- against simulation of the loop ------------------------------------------------------------

def simulate_loop(Am, Bm, Cm, machine, x0, t_end, mode0, rtol=1e-10):
    """Event-driven reference of y = C x, x' = A x + B u, u = -out(mode, y): integrate each
    mode's smooth ODE with solve_ivp (DOP853, rtol 1e-10) until y reaches one of the mode's
    thresholds in its direction (a terminal event), switch the mode, continue. Also records
    the extrema of y (events on y' = 0). ``mode0`` is the relay's initial mode (consistent with
y(0)). Returns the switch times, the extrema and a list
    of (t0, t1, dense solution)."""
    out, rules, _ = machine
    mode = mode0
    Am, Bm, Cm = (np.asarray(M, dtype=float) for M in (Am, Bm, Cm))
    t0, x = 0.0, np.asarray(x0, dtype=float)
    switches, extrema, pieces = [], [], []
    while t0 < t_end:
        g = out[mode]

        def f(t, z, g=g):
            return Am @ z - Bm * g(Cm @ z)
        events = []
        mine = [(thr, d, new) for m, thr, d, new in rules if m == mode]
        for thr, d, _ in mine:
            def ev(t, z, thr=thr):
                return Cm @ z - thr
            ev.terminal, ev.direction = True, d
            events.append(ev)
        def peak(t, z, f=f):
            return Cm @ f(t, z)
        peak.terminal, peak.direction = False, 0
        events.append(peak)
        sol = solve_ivp(f, (t0, t_end), x, method="DOP853", rtol=rtol, atol=1e-13,
                        events=events, dense_output=True)
        assert sol.status >= 0
        pieces.append((t0, sol.t[-1], sol.sol))
        extrema += [(te, float(Cm @ ye)) for te, ye in zip(sol.t_events[-1], sol.y_events[-1],
                                                             strict=True)]
        if sol.status == 0:
            break
        k = next(i for i in range(len(mine)) if sol.t_events[i].size)
        t0, x = float(sol.t_events[k][0]), sol.y_events[k][0]
        switches.append((t0, mode, mine[k][2]))
        extrema.append((t0, float(Cm @ x)))  # y' jumps at a switch: a corner may be a peak
        mode = mine[k][2]
    return switches, extrema, pieces


def measured_cycle(Cm, switches, extrema, pieces, into, last=4):
    """Period (mean spacing of the last switches into mode ``into``, checked settled),
    peak amplitude and first-harmonic amplitude of y over the last period."""
    ts = np.array([t for t, _, new in switches if new == into])
    T = np.diff(ts[-last - 1:])
    assert np.ptp(T) < 1e-7 * T.mean(), "not settled"
    T, t1 = T.mean(), ts[-1]
    t0 = t1 - T
    peak = max(abs(v) for t, v in extrema if t0 <= t <= t1)
    w = 2 * PI / T
    re = im = 0.0
    for a, b, sol in pieces:
        lo, hi = max(a, t0), min(b, t1)
        if hi > lo:
            def y(t, sol=sol):
                return float(np.asarray(Cm, float) @ sol(t))
            re += quad(lambda t: y(t) * math.cos(w * t), lo, hi, epsabs=1e-13, limit=200)[0]
            im += quad(lambda t: y(t) * math.sin(w * t), lo, hi, epsabs=1e-13, limit=200)[0]
    return T, peak, (w / PI) * math.hypot(re, im)


THIRD = ([[0, 1, 0], [0, 0, 1], [0, -2, -3]], [1, 0, 0])  # x''' + 3 x'' + 2 x' = K u, y = x


def exact_relay_period(Am, Bm, Cm, D):
    """Exact period of the symmetric relay oscillation (Tsypkin's method): with u = -D on a
    half period T/2 from a switch at y = 0, x(T/2) = Phi x0 - D Gamma must equal -x0
    (Phi = e^{A T/2}, Gamma = int_0^{T/2} e^{A t} B dt, from the exponential of the
    augmented matrix [[A, B], [0, 0]]), and C x0 = 0 fixes T/2."""
    n = len(Bm)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = Am, Bm

    def y0(half):
        E = expm(M * half)
        return np.asarray(Cm, float) @ np.linalg.solve(np.eye(n) + E[:n, :n], D * E[:n, n])
    grid = np.linspace(0.1, 10, 100)
    vals = [y0(h) for h in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    return 2 * brentq(y0, grid[k], grid[k + 1], xtol=1e-15)


def test_relay_feedback_third_order_against_simulation():
    """Relay feedback on K/(s(s+1)(s+2)) settles into a stable oscillation. The event-driven
    reference reproduces the exact period (Tsypkin's half-period condition, 4.55107...) to
    1e-9. The describing function's 2 pi/sqrt(2) = 4.4429 is 2.4% short, and its amplitude
    4 D K/(6 pi) = 0.6366 is 4.7% below the simulated first harmonic (0.6678) and 3.6% below
    the peak (0.6601): the usual accuracy of a DF prediction on a third-order plant."""
    K, D = 3.0, 1.0
    pred = ds.limit_cycles(third_order(K), "relay", D=D)[0]
    Am, Cm = THIRD
    sw, ex, pc = simulate_loop(Am, [0, 0, K], Cm, relay_rules(D, -D, 0.0, 0.0),
                               [0.1, 0, 0], 120.0, "hi")
    T, peak, A1 = measured_cycle(Cm, sw, ex, pc, "hi")
    assert abs(T / exact_relay_period(np.array(Am, float), [0, 0, K], Cm, D) - 1) < 1e-9
    assert abs(pred.period / T - 1) < 0.03
    assert abs(pred.amplitude / A1 - 1) < 0.06
    assert abs(pred.amplitude / peak - 1) < 0.05


def test_relay_with_hysteresis_on_an_integrator_against_exact_triangle_wave():
    """y' = K u, u = -relay(y): y ramps at slope K D between -h and h, a triangle wave of
    amplitude h and period 4 h/(K D) exactly. The simulation reference reproduces it; the
    describing function gets the amplitude exactly (A = h) but the period is
    pi^2 h/(2 K D), pi^2/8 = 1.234 times the true one (the integrator filters the
    square wave poorly)."""
    K, D, h = 2.0, 0.5, 0.2
    sw, ex, pc = simulate_loop([[0.0]], [K], [1.0], relay_rules(D, -D, h, -h), [0.05], 10.0,
                               "hi")
    T, peak, A1 = measured_cycle([1.0], sw, ex, pc, "hi")
    assert abs(T - 4 * h / (K * D)) < 1e-9 and abs(peak - h) < 1e-9
    assert abs(A1 - 8 * h / PI ** 2) < 1e-8  # first harmonic of a triangle wave of peak h
    pred = ds.limit_cycles(K / s, "relay", D=D, hysteresis=h)[0]
    assert abs(pred.amplitude - h) < 1e-14
    assert abs(pred.period / T - PI ** 2 / 8) < 1e-9


def test_relay_with_hysteresis_second_order_against_simulation():
    """Hysteretic relay on K/(s(s+1)) (K = 2, D = 1, h = 0.1): the simulated cycle settles
    and the prediction is within 0.6% in period and 1.1% in first-harmonic amplitude
    (3.3% of the peak)."""
    K, D, h = 2.0, 1.0, 0.1
    pred = ds.limit_cycles(K / (s * (s + 1)), "relay", D=D, hysteresis=h)[0]
    sw, ex, pc = simulate_loop([[0, 1], [0, -1]], [0, K], [1, 0], relay_rules(D, -D, h, -h),
                               [0.3, 0], 60.0, "hi")
    T, peak, A1 = measured_cycle([1, 0], sw, ex, pc, "hi")
    assert abs(pred.period / T - 1) < 0.01
    assert abs(pred.amplitude / A1 - 1) < 0.02
    assert abs(pred.amplitude / peak - 1) < 0.04


def test_saturation_against_simulation():
    """K = 20 with saturation at 0.7 on K/(s(s+1)(s+2)): the simulated cycle (the loop grows
    from a small start until the saturation holds it) matches the prediction within 1.9% in
    period and 4.0% in first-harmonic amplitude (2.9% of the peak): the saturation is
    driven four times past its break, so the plant sees a near square wave."""
    K, a = 20.0, 0.7
    pred = ds.limit_cycles(third_order(K), "saturation", limit=a)[0]
    Am, Cm = THIRD
    sw, ex, pc = simulate_loop(Am, [0, 0, K], Cm, saturation_rules(a), [0.01, 0, 0], 150.0,
                               "lin")
    T, peak, A1 = measured_cycle(Cm, sw, ex, pc, "hi")
    assert abs(pred.period / T - 1) < 0.03
    assert abs(pred.amplitude / A1 - 1) < 0.05


@pytest.mark.parametrize("off", [0.05, 0.049, 0.03])
def test_dead_zone_relay_cycles_against_simulation(off):
    """Relay with dead zone (on = 0.05), without and with hysteresis, on 1/(s(s+1)(s+2)):
    started well above the unstable cycle, the loop settles on the stable (largest) one;
    the prediction is within 1.6% in period and 3.3% in first-harmonic amplitude."""
    D, on = 1.0, 0.05
    res = ds.limit_cycles(third_order(1.0), "relay_dead_zone", D=D, on=on, off=off)
    big = max(res, key=lambda c: c.amplitude)
    assert big.stable is True
    Am, Cm = THIRD
    sw, ex, pc = simulate_loop(Am, [0, 0, 1.0], Cm, dz_relay_rules(D, on, off), [0.5, 0, 0],
                               150.0, "p")
    T, peak, A1 = measured_cycle(Cm, sw, ex, pc, "p")
    assert abs(big.period / T - 1) < 0.02
    assert abs(big.amplitude / A1 - 1) < 0.04


def test_relay_feedback_in_dynsims_simulator():
    """The same relay loop written with sign() and run by dynsim's own simulator (sign as a
    held mode switching at x1 = 0): its settled period, twice the spacing of the last
    switches, is the exact relay period (Tsypkin) to 1e-8, so the DF prediction's 2.4%
    gap is the describing function's, not the simulator's."""
    x1, x2, x3 = sp.symbols("x1 x2 x3")
    K, D = 3.0, 1.0
    ss = ds.StateSpace([x2, x3, -3 * x3 - 2 * x2 - K * D * sp.sign(x1)], [x1, x2, x3])
    res = ss.simulate((0, 120), x0={"x1": 0.1, "x2": 0, "x3": 0}, rtol=1e-10, atol=1e-12)
    assert res.status == "ok"
    ts = np.array([e.t for e in res.switches])
    halves = np.diff(ts[-6:])
    assert np.ptp(halves) < 1e-8
    exact = exact_relay_period(np.array(THIRD[0], float), [0, 0, K], THIRD[1], D)
    assert abs(2 * halves.mean() / exact - 1) < 1e-8
    pred = ds.limit_cycles(third_order(K), "relay", D=D)[0]
    assert abs(pred.period / exact - 1) < 0.03


def dead_zone_rules(delta, k):
    out = {"in": lambda x: 0.0, "hi": lambda x: k * (x - delta), "lo": lambda x: k * (x + delta)}
    rules = [("in", delta, +1, "hi"), ("hi", delta, -1, "in"), ("in", -delta, -1, "lo"),
             ("lo", -delta, +1, "in")]
    return out, rules, "in"


def test_dead_zone_cycle_is_unstable_in_simulation():
    """Dead zone (delta = 0.1, slope 4) on 2.5/(s(s+1)(s+2)): the full-gain loop is unstable
    (4 * 2.5/6 > 1) and small signals see no gain, so the one predicted cycle (A = 0.3128)
    is unstable (Loeb). Simulated: started at half that amplitude the motion dies into the
    dead zone; started at twice it, it grows without bound."""
    delta, k = 0.1, 4.0
    (cyc,) = ds.limit_cycles(2.5 / (s * (s + 1) * (s + 2)), "dead_zone", delta=delta, slope=k)
    assert cyc.stable is False
    Am, Cm = THIRD
    machine = dead_zone_rules(delta, k)
    sw, ex, pc = simulate_loop(Am, [0, 0, 2.5], Cm, machine, [0.5 * cyc.amplitude, 0, 0], 80.0,
                               "hi")
    _, t_last, sol = pc[-1]
    assert t_last == 80.0 and abs(Cm @ sol(t_last)) <= delta * (1 + 1e-9)
    assert np.linalg.norm(sol(t_last)[1:]) < 1e-6  # at rest
    sw, ex, pc = simulate_loop(Am, [0, 0, 2.5], Cm, machine, [2 * cyc.amplitude, 0, 0], 80.0,
                               "hi")
    assert max(abs(v) for _, v in ex) > 100 * cyc.amplitude


def quantizer_rules(q, levels=30):
    out = {m: (lambda x, m=m: m * q) for m in range(-levels, levels + 1)}
    rules = [(m, (m + 0.5) * q, +1, m + 1) for m in range(-levels, levels)] + \
            [(m, (m - 0.5) * q, -1, m - 1) for m in range(-levels + 1, levels + 1)]
    return out, rules, 0


@pytest.mark.parametrize("K", [7.0, 6.5])
def test_quantizer_cycle_against_simulation(K):
    """Quantized feedback (step 0.1) around K/(s(s+1)(s+2)), started at y = 0.1, settles on
    the smallest stable predicted cycle: within 0.7% in period and 2% in first-harmonic
    amplitude."""
    q = 0.1
    res = ds.limit_cycles(third_order(K), "quantizer", step=q)
    first = next(c for c in res if c.stable)
    Am, Cm = THIRD
    sw, ex, pc = simulate_loop(Am, [0, 0, K], Cm, quantizer_rules(q), [0.1, 0, 0], 300.0, 1)
    T, peak, A1 = measured_cycle(Cm, sw, ex, pc, 1)
    assert abs(first.period / T - 1) < 0.01
    assert abs(first.amplitude / A1 - 1) < 0.02


# -- backlash -----------------------------------------------------------------------------

def play_harmonic(A, b, slope=1.0):
    """First harmonic of the play operator's steady output to A sin(theta). On a monotone
    input segment the play operator is p(theta) = clip(p_start, x - b, x + b) with p_start
    its value at the segment's start (its defining property); march two periods of halves
    from p = 0 and integrate slope * p of the second period by quad, split where the clip
    changes branch (brentq on x(theta) -+ b - p_start)."""
    p = 0.0
    b1 = a1 = 0.0
    for period in range(2):
        for lo, hi in ((-PI / 2, PI / 2), (PI / 2, 3 * PI / 2)):
            p0 = p

            def y(z, p0=p0):
                return slope * min(max(p0, A * math.sin(z) - b), A * math.sin(z) + b)
            cuts = [lo, hi]
            for off in (b, -b):
                def g(z, off=off, p0=p0):
                    return A * math.sin(z) - off - p0
                if g(lo) * g(hi) < 0:
                    cuts.append(brentq(g, lo, hi, xtol=1e-15))
            cuts.sort()
            if period == 1:
                for t0, t1 in zip(cuts[:-1], cuts[1:], strict=True):
                    b1 += quad(lambda z: y(z) * math.sin(z), t0, t1, epsabs=1e-13 * A,
                               epsrel=1e-12)[0] / PI
                    a1 += quad(lambda z: y(z) * math.cos(z), t0, t1, epsabs=1e-13 * A,
                               epsrel=1e-12)[0] / PI
            p = y(hi) / slope
    return complex(b1, a1) / A


@pytest.mark.parametrize("A", [0.12, 0.5, 1.0, 3.7, 40.0])
@pytest.mark.parametrize("width, slope", [(0.2, 1.0), (0.2, 2.5)])
def test_backlash_N_is_the_first_harmonic(A, width, slope):
    """Backlash (play operator, total play width): N(A) equals the first harmonic of the
    play operator's steady output; N = 0 when A <= width/2 (the output never moves)."""
    N = ds.describing_function("backlash", A, width=width, slope=slope)
    assert close(N, play_harmonic(A, width / 2, slope))
    assert ds.describing_function("backlash", 0.09, width=width) == 0


def test_backlash_phase_increases_with_amplitude():
    """The scan inverts arg N(A): it must rise monotonically from -pi/2 to 0."""
    A = np.geomspace(0.1 * (1 + 1e-9), 1e4, 20001)
    ph = np.angle(ds.describing_function("backlash", A, width=0.2))
    assert np.all(np.diff(ph) > 0) and ph[0] < -PI / 2 + 1e-3 and ph[-1] > -1e-4


@pytest.mark.parametrize("K, count", [(2.0, 0), (5.0, 2), (20.0, 2)])
def test_backlash_cycles_all_found(K, count):
    """Backlash (width 0.2) in the loop of K/(s(s+1)): the intersections with the locus
    are counted independently by scanning A (for each A the w with
    arg G = -pi/2 - atan w = arg C(A), then the sign of |G| - |C|); each cycle returned
    satisfies the balance with N from the quadrature harmonic; the small-amplitude one
    (A near the half play) is unstable, the larger stable."""
    b = 0.1
    res = ds.limit_cycles(K / (s * (s + 1)), "backlash", width=2 * b)

    def gap(A):
        C = -1 / ds.describing_function("backlash", A, width=2 * b)
        ph = math.atan2(C.imag, C.real)
        w = math.tan(-PI / 2 - ph)
        return K / (w * math.sqrt(1 + w * w)) - abs(C)
    f = np.array([gap(A) for A in np.geomspace(b * (1 + 1e-6), 1e3 * b, 20001)])
    assert np.count_nonzero(np.diff(np.sign(f))) == count == len(res)
    assert [c.stable for c in sorted(res, key=lambda c: c.amplitude)] == [False, True][:count]
    for c in res:
        G = K / (1j * c.omega * (1j * c.omega + 1))
        assert abs(1 + G * play_harmonic(c.amplitude, b)) < 1e-9
    if not count:
        assert "does not meet" in res.reason


def simulate_backlash_loop(K, b, y0, t_end):
    """Event-driven reference of y'' + y' = K u, u = -p, p the play operator of y with half
    play b: in mode "up" p = y - b until y' falls through 0, in "down" p = y + b until y'
    rises through 0, in "hold" p is constant until y reaches p + b (-> up) or p - b
    (-> down). solve_ivp DOP853 at rtol 1e-10 per segment. Same output as simulate_loop."""
    Am = np.array([[0.0, 1.0], [0.0, -1.0]])
    Bm = np.array([0.0, K])
    t0, z, mode, p = 0.0, np.array([y0, 0.0]), "hold", y0 - b  # at rest, gap just closed
    switches, extrema, pieces = [], [], []
    while t0 < t_end:
        law = {"up": lambda y: y - b, "down": lambda y: y + b, "hold": lambda y, p=p: p}[mode]

        def f(t, z, law=law):
            return Am @ z - Bm * law(z[0])
        if mode == "hold":
            evs = [((lambda t, z, p=p: z[0] - p - b), +1, "up"),
                   ((lambda t, z, p=p: z[0] - p + b), -1, "down")]
        else:
            evs = [((lambda t, z: z[1]), -1 if mode == "up" else +1, "hold")]
        events = []
        for g, d, _ in evs:
            g.terminal, g.direction = True, d
            events.append(g)

        def peak(t, z):
            return z[1]
        peak.terminal, peak.direction = False, 0
        events.append(peak)
        sol = solve_ivp(f, (t0, t_end), z, method="DOP853", rtol=1e-10, atol=1e-13,
                        events=events, dense_output=True)
        pieces.append((t0, sol.t[-1], sol.sol))
        extrema += [(te, ye[0]) for te, ye in zip(sol.t_events[-1], sol.y_events[-1],
                                                   strict=True)]
        if sol.status == 0:
            break
        k = next(i for i in range(len(evs)) if sol.t_events[i].size)
        t0, z = float(sol.t_events[k][0]), sol.y_events[k][0]
        new = evs[k][2]
        if new == "hold":
            p = law(z[0])
        switches.append((t0, mode, new))
        extrema.append((t0, z[0]))  # up/down -> hold is where y' = 0: a peak
        mode = new
    return switches, extrema, pieces


@pytest.mark.parametrize("K", [5.0, 20.0])
def test_backlash_servo_against_simulation(K):
    """A position servo K/(s(s+1)) with backlash of play 0.2 in the feedback: the stable
    predicted cycle against the event-driven simulation started outside the unstable one.
    Seen: K = 5 (A = 0.2021, period 3.948) within 1.1% in period and 2.9% in first-harmonic
    amplitude; K = 20 within 0.3% and 1.3%."""
    b = 0.1
    stable = [c for c in ds.limit_cycles(K / (s * (s + 1)), "backlash", width=2 * b)
              if c.stable]
    assert len(stable) == 1
    sw, ex, pc = simulate_backlash_loop(K, b, 0.5, 150.0)
    T, peak, A1 = measured_cycle([1, 0], sw, ex, pc, "up")
    assert abs(stable[0].period / T - 1) < 0.02
    assert abs(stable[0].amplitude / A1 - 1) < 0.04


def test_coulomb_friction_cycle_against_simulation():
    """Coulomb plus viscous friction F = Fc sign(v) + b v closing the loop around
    v = K/(s+1)^3 (-F): a relay in the velocity plus a gain; the event-driven simulation's
    settled cycle is within 1% in period and 3% in first-harmonic amplitude of the
    prediction w = sqrt 3, A = 4 Fc/(pi (8/K - b)) (seen: 0.5% and 1.9%)."""
    K, Fc, b = 16.0, 0.3, 0.2
    (pred,) = ds.limit_cycles(K / (s + 1) ** 3, "coulomb_friction", Fc=Fc, viscous=b)
    machine = ({"hi": lambda v: Fc + b * v, "lo": lambda v: -Fc + b * v},
               [("lo", 0.0, +1, "hi"), ("hi", 0.0, -1, "lo")], "hi")
    Am, Cm = [[0, 1, 0], [0, 0, 1], [-1, -3, -3]], [1, 0, 0]
    sw, ex, pc = simulate_loop(Am, [0, 0, K], Cm, machine, [0.1, 0, 0], 80.0, "hi")
    T, peak, A1 = measured_cycle(Cm, sw, ex, pc, "hi")
    assert abs(pred.period / T - 1) < 0.01
    assert abs(pred.amplitude / A1 - 1) < 0.03


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_nonfinite_coefficient_in_g_is_named(bad):
    """DF14: 1/(s (s + nan) (s + 2)) folds to nan and was reported as 'G(s) = nan is
    zero: there is no loop'; the NaN (or infinity) is named instead."""
    s = ds.s
    with pytest.raises(ds.ModelError, match="G\\(s\\) holds (NaN|an infinity)"):
        ds.limit_cycles(1 / (s * (s + bad) * (s + 2)), "relay", D=1)

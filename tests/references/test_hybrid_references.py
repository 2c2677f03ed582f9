"""The hybrid references checked against each other: every hand-switched SciPy run (DOP853,
rtol 1e-10) against its closed form, and each closed form against a first-principles fact
(energy balance, momentum, a series summed term by term, an independent algorithm). These
are the ground truth for issue 8's correctness targets, so none of them uses dynsim."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.references import hybrid as H

TOL = 1e-8


# a. spring-mass with Coulomb friction --------------------------------------------------------

@pytest.mark.parametrize("x0, Fc, Fs", [(1.0, 0.05, 0.12), (-0.7, 0.03, 0.03),
                                        (2.0, 0.2, 0.5)])
def test_coulomb_oscillator_matches_event_driven_scipy(x0, Fc, Fs):
    # m x'' = -k x - Fc sign(x'): harmonic half cycles about +-Fc/k, sticking at the first
    # turning point inside |x| <= Fs/k; the SciPy run switches the friction's sign by hand
    m, k = 2.0, 3.0
    cf = H.CoulombOscillator(m, k, Fc, Fs, x0)
    t_end = cf.t_stick + 3.0
    ref = H.coulomb_oscillator_reference(m, k, Fc, Fs, x0, 0.0, t_end)
    t = np.linspace(0, t_end, 3001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t), atol=TOL)
    np.testing.assert_allclose(ref(t)[1], cf.v(t), atol=TOL)
    # one switch per half cycle and one stick: a handful of events, no chatter
    labels = [entry[1] for entry in ref.log]
    assert labels == ["reverse"] * (cf.half_cycles - 1) + ["stick"]
    np.testing.assert_allclose(ref.times(""), cf.t_turning[1:], atol=TOL)
    np.testing.assert_allclose([entry[2][0] for entry in ref.log], cf.turning[1:], atol=TOL)


def test_coulomb_turning_points_follow_the_energy_balance():
    # between turning points (v = 0 at both) the spring energy lost equals the friction work:
    # k (a_n^2 - a_(n+1)^2)/2 = Fc |a_n - a_(n+1)|, so the amplitude falls by 2 Fc/k
    m, k, Fc, Fs = 1.0, 4.0, 0.1, 0.3
    cf = H.CoulombOscillator(m, k, Fc, Fs, 1.3)
    a = cf.turning
    np.testing.assert_allclose(k * (a[:-1] ** 2 - a[1:] ** 2) / 2, Fc * np.abs(np.diff(a)),
                               rtol=1e-14)
    np.testing.assert_allclose(np.abs(a[:-1]) - np.abs(a[1:]), 2 * Fc / k, rtol=1e-12)
    # it sticks at the first turning point with |k a| <= Fs, at N half periods
    assert abs(k * a[-1]) <= Fs and np.all(np.abs(k * a[:-1]) > Fs)
    assert cf.t_stick == pytest.approx(cf.half_cycles * math.pi * math.sqrt(m / k), rel=1e-15)


def test_coulomb_mass_stays_exactly_where_it_sticks():
    # after sticking nothing can move it (|k x| <= Fs and no other force): exactly constant
    cf = H.CoulombOscillator(1.0, 1.0, 0.05, 0.12, 1.0)
    t = np.linspace(cf.t_stick, cf.t_stick + 50, 101)
    ref = H.coulomb_oscillator_reference(1.0, 1.0, 0.05, 0.12, 1.0, 0.0, cf.t_stick + 50)
    assert np.all(cf.x(t) == cf.x_stick) and np.all(cf.v(t) == 0.0)
    assert np.ptp(ref(t[1:])[0]) == 0.0 and np.all(ref(t[1:])[1] == 0.0)
    assert cf.x_stick == pytest.approx(-0.1, abs=1e-15)  # 1, -0.9, 0.8, ..., -0.1


def test_coulomb_start_inside_the_stick_band_never_moves():
    # released at |k x0| <= Fs the spring cannot overcome static friction
    cf = H.CoulombOscillator(1.0, 1.0, 0.05, 0.2, 0.15)
    ref = H.coulomb_oscillator_reference(1.0, 1.0, 0.05, 0.2, 0.15, 0.0, 10.0)
    assert cf.half_cycles == 0 and np.all(cf.x(np.linspace(0, 10, 11)) == 0.15)
    assert ref.log == [] and np.all(ref(np.linspace(0, 10, 11))[0] == 0.15)


# b. mass on a moving belt --------------------------------------------------------------------

BELTS = [  # m, k, Fc, Fs, vb
    (1.0, 1.0, 0.5, 1.0, 0.2),
    (0.5, 2.0, 0.3, 0.9, 0.7),
    (2.0, 5.0, 0.0, 1.0, 1.5),  # no kinetic friction: a symmetric slip arc about 0
]


@pytest.mark.parametrize("m, k, Fc, Fs, vb", BELTS)
def test_belt_period_and_stick_fraction_match_the_closed_form(m, k, Fc, Fs, vb):
    # the stick-slip limit cycle: stick from (2 Fc - Fs)/k to Fs/k at vb, slip on a harmonic
    # arc about +Fc/k; the SciPy run (stick mode x' = vb, slip mode with kinetic friction)
    # measures the period and stick fraction over 20 cycles from its mode switches
    cf = H.BeltLimitCycle(m, k, Fc, Fs, vb)
    ref = H.belt_reference(m, k, Fc, Fs, vb, 0.0, vb, 21.5 * cf.period)
    period, frac, n = H.cycle_statistics(ref.times("stick"), ref.times("break"))
    assert n == 20
    assert period == pytest.approx(cf.period, abs=TOL)
    assert frac == pytest.approx(cf.stick_fraction, abs=TOL)
    # every stick starts at (2 Fc - Fs)/k and every break-away happens at Fs/k
    np.testing.assert_allclose([e[2][0] for e in ref.log if e[1] == "stick"], cf.x_stick,
                               atol=TOL)
    np.testing.assert_allclose([e[2][0] for e in ref.log if e[1] == "break"], cf.x_break,
                               atol=1e-12)


@pytest.mark.parametrize("m, k, Fc, Fs, vb", BELTS)
def test_belt_trajectory_matches_the_closed_form(m, k, Fc, Fs, vb):
    cf = H.BeltLimitCycle(m, k, Fc, Fs, vb)
    x0 = -0.3 * Fs / k  # stuck inside the band at the start
    t_end = 20 * cf.period
    ref = H.belt_reference(m, k, Fc, Fs, vb, x0, vb, t_end)
    t = np.linspace(0, t_end, 4001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t, x0), atol=TOL)
    np.testing.assert_allclose(ref(t)[1], cf.v(t, x0), atol=TOL)


def test_belt_slip_arc_conserves_its_energy_and_ends_on_the_belt_speed():
    # in slip the mass is a harmonic oscillator about Fc/k (kinetic friction a constant
    # force): its energy m v^2/2 + k (x - Fc/k)^2/2 is the same at break-away (Fs/k, vb)
    # and at the stick (x_s, vb), which forces x_s - Fc/k = -(Fs - Fc)/k
    m, k, Fc, Fs, vb = 1.0, 1.0, 0.5, 1.0, 0.2
    cf = H.BeltLimitCycle(m, k, Fc, Fs, vb)

    def energy(x, v):
        return m * v**2 / 2 + k * (x - Fc / k) ** 2 / 2

    assert energy(cf.x_break, vb) == pytest.approx(energy(cf.x_stick, vb), rel=1e-15)
    assert cf.x_stick == pytest.approx((2 * Fc - Fs) / k, rel=1e-15)
    # the slip arc integrated on its own from break-away reaches v = vb after t_slip
    sol = solve_ivp(lambda t, y: [y[1], (-k * y[0] + Fc) / m], (0, cf.t_slip),
                    [cf.x_break, vb], method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.y[:, -1], [cf.x_stick, vb], atol=1e-10)
    assert cf.t_stick == pytest.approx((cf.x_break - cf.x_stick) / vb, rel=1e-15)


def test_belt_reaches_the_same_limit_cycle_from_a_slipping_start():
    # starting at rest (v_rel = -vb) far outside the band the mass slips, passes v_rel = 0
    # twice where the spring exceeds Fs, then sticks; from its first break-away on the motion
    # is the limit cycle (the stick phase forgets the initial state), so the cycles are
    # counted from the second stick
    m, k, Fc, Fs, vb = 0.5, 2.0, 0.3, 0.9, 0.7
    cf = H.BeltLimitCycle(m, k, Fc, Fs, vb)
    ref = H.belt_reference(m, k, Fc, Fs, vb, -0.85, 0.0, 10.5 * cf.period)
    assert [e[1] for e in ref.log[:3]] == ["reverse", "reverse", "stick"]
    period, frac, _ = H.cycle_statistics(ref.times("stick")[1:], ref.times("break"))
    assert period == pytest.approx(cf.period, abs=TOL)
    assert frac == pytest.approx(cf.stick_fraction, abs=TOL)


def test_belt_with_viscous_friction_still_sticks_at_the_band_edge():
    # with a viscous part b v_rel the holding force is still -k x (v_rel = 0 in stick), so
    # break-away stays at Fs/k; the slip arc is damped, and the cycle still repeats exactly
    m, k, Fc, Fs, vb, b = 1.0, 1.0, 0.5, 1.0, 0.2, 0.05
    ref = H.belt_reference(m, k, Fc, Fs, vb, 0.0, vb, 60.0, b=b)
    breaks = [e[2][0] for e in ref.log if e[1] == "break"]
    assert len(breaks) >= 5
    np.testing.assert_allclose(breaks, Fs / k, atol=1e-12)
    starts = ref.times("stick")
    assert np.ptp(np.diff(starts)) < 1e-8  # a fixed period from the first stick on


def test_belt_reference_refuses_the_tangential_case():
    with pytest.raises(ValueError, match="tangentially"):
        H.belt_reference(1.0, 1.0, 0.5, 0.5, 0.2, 0.0, 0.2, 10.0)


# c. block under a ramp force -----------------------------------------------------------------

def test_ramp_force_breaks_away_exactly_at_Fs_over_c():
    # m x'' = c t - F: stuck (x exactly constant) while c t <= Fs, then kinetic friction
    m, c, Fc, Fs, x0 = 2.0, 0.5, 0.6, 1.0, 0.3
    cf = H.RampBreakaway(m, c, Fc, Fs, x0)
    ref = H.ramp_reference(m, c, Fc, Fs, x0, 6.0)
    assert cf.t_break == Fs / c
    assert ref.times("break") == pytest.approx([Fs / c], abs=1e-12)
    before = np.linspace(0, Fs / c, 101)
    assert np.all(cf.x(before) == x0) and np.all(ref(before[:-1])[0] == x0)
    t = np.linspace(0, 6.0, 1001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t), atol=TOL)
    np.testing.assert_allclose(ref(t)[1], cf.v(t), atol=TOL)
    # Newton's second law in the slip phase: m v' = c t - Fc
    ts = np.linspace(2.5, 6.0, 8)
    dv = (cf.v(ts + 1e-6) - cf.v(ts - 1e-6)) / 2e-6
    np.testing.assert_allclose(m * dv, c * ts - Fc, atol=1e-7)


# d. relays -----------------------------------------------------------------------------------

@pytest.mark.parametrize("D, h, x0, u0", [(2.0, 0.3, 0.1, 1.0), (0.5, 1.0, -1.0, -1.0)])
def test_relay_with_hysteresis_on_an_integrator_is_a_triangle_wave(D, h, x0, u0):
    # x' = -D relay(x), thresholds +-h, levels +-1: x sweeps between -h and h at rate D,
    # period 4 h / D, amplitude h
    cf = H.RelayIntegrator(D, h, -h, x0=x0, u0=u0)
    assert cf.period == pytest.approx(4 * h / D, rel=1e-15)
    t_end = 5 * cf.period
    ref = H.relay_integrator_reference(D, h, -h, 1.0, -1.0, x0, u0, t_end)
    np.testing.assert_allclose(ref.times(""), cf.switch_times(t_end), atol=1e-12)
    t = np.linspace(0, t_end, 2001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t), atol=1e-12)
    late = t > cf.switch_times(t_end)[0]
    assert cf.x(t)[late].max() == pytest.approx(h, abs=D * t_end / 2000)
    assert cf.x(t)[late].min() == pytest.approx(-h, abs=D * t_end / 2000)
    assert np.all(np.abs(cf.x(t)[late]) <= h + 1e-15)


def test_asymmetric_relay_legs():
    # levels high = 2, low = -0.5 and band [off, on] = [-0.2, 0.6]: the falling leg takes
    # 0.8/(D 2), the rising one 0.8/(D 0.5)
    D = 1.5
    cf = H.RelayIntegrator(D, 0.6, -0.2, high=2.0, low=-0.5, x0=0.0, u0=-0.5)
    ref = H.relay_integrator_reference(D, 0.6, -0.2, 2.0, -0.5, 0.0, -0.5, 10.0)
    sw = cf.switch_times(10.0)
    np.testing.assert_allclose(ref.times(""), sw, atol=1e-12)
    np.testing.assert_allclose(np.diff(sw)[::2], 0.8 / (D * 2.0), rtol=1e-12)
    np.testing.assert_allclose(np.diff(sw)[1::2], 0.8 / (D * 0.5), rtol=1e-12)


@pytest.mark.parametrize("x0, r", [(-0.8, 0.4), (0.9, -0.3), (0.2, 0.2)])
def test_relay_on_a_first_order_lag_slides_at_the_reference(x0, r):
    # tau x' = -x + sign(r - x): exponential approach to the surface x = r, then a sliding
    # mode with the equivalent control u_eq = r; x stays at r exactly
    tau = 0.5
    cf = H.RelayLag(tau, r, x0)
    ref = H.relay_lag_reference(tau, r, x0, 3.0)
    t = np.linspace(0, 3.0, 1001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t), atol=TOL)
    if x0 != r:
        assert ref.times("slide") == pytest.approx([cf.t_reach], abs=1e-9)
        s = 1.0 if x0 < r else -1.0
        assert cf.x(cf.t_reach - 1e-12) == pytest.approx(r, abs=1e-11)
        assert s + (x0 - s) * math.exp(-cf.t_reach / tau) == pytest.approx(r, abs=1e-14)
    after = t[t > cf.t_reach]
    assert np.all(cf.x(after) == r) and np.all(cf.u(after) == r)
    assert np.all(ref(after)[0] == r)


# e. bouncing ball ----------------------------------------------------------------------------

def test_bouncing_ball_impact_times_and_accumulation():
    # dropped from h with restitution e: impacts at T_n = t1 + 2 t1 e (1 - e^(n-1))/(1 - e),
    # accumulating at t1 (1 + e)/(1 - e)
    h, e, g = 1.0, 0.8, 9.81
    cf = H.BouncingBall(h, e, g)
    ref = H.bouncing_ball_reference(h, e, g, 40)
    np.testing.assert_allclose(ref.times("impact"), cf.impact_times(40), atol=1e-12)
    # each impact reverses the velocity scaled by e
    for _, _, before, after in ref.log:
        assert after[1] == pytest.approx(-e * before[1], rel=1e-15)
    # the series of flight times, summed term by term, converges to the accumulation time
    flights = math.fsum([cf.t1] + [2 * cf.t1 * e**n for n in range(1, 400)])
    assert cf.t_rest == pytest.approx(flights, rel=1e-15)
    assert cf.t_rest == pytest.approx(math.sqrt(2 * h / g) * 9, rel=1e-15)  # (1.8/0.2)
    t = np.linspace(0, ref.times("impact")[-1], 4001)
    np.testing.assert_allclose(ref(t)[0], cf.x(t), atol=TOL)


def test_bouncing_ball_rests_after_the_accumulation_time():
    cf = H.BouncingBall(1.0, 0.8)
    t = np.linspace(cf.t_rest, cf.t_rest + 10, 50)
    assert np.all(cf.x(t) == 0.0) and np.all(cf.v(t) == 0.0)
    # just before it the heights are tiny and never below the floor
    near = np.linspace(cf.t_rest * 0.99, cf.t_rest, 1000)
    assert np.all(cf.x(near) >= 0.0) and cf.x(near).max() < 1e-3


# f. play operator ----------------------------------------------------------------------------

@pytest.mark.parametrize("A, w, y0, phase", [(1.0, 0.6, 0.0, 0.0), (2.0, 1.0, 1.0, 0.7),
                                             (0.25, 0.6, 0.1, 0.0),
                                             (1.0, 0.0, math.sin(1.0), 1.0)])
def test_play_operator_on_a_sine(A, w, y0, phase):
    # three independent evaluations of the play operator: the closed form by monotone
    # stretches, the Krasnosel'skii recursion on samples including the extrema, and an
    # event-driven SciPy run of y' = x' while the gap is taken up
    omega, t_end = 1.3, 20.0
    t = np.linspace(0, t_end, 4001)
    y = H.play_sine(t, A, omega, w, y0, phase)
    ext = (math.pi / 2 + np.arange(-2, 12) * math.pi - phase) / omega
    grid = np.unique(np.concatenate([t, ext[(ext > 0) & (ext < t_end)]]))
    rec = H.play_discrete(A * np.sin(omega * grid + phase), w, y0)
    np.testing.assert_allclose(np.interp(t, grid, rec), y, atol=1e-14)
    if w > 0:
        ref = H.play_reference(A, omega, w, y0, t_end, phase)
        np.testing.assert_allclose(ref(t)[0], y, atol=TOL)
    x = A * np.sin(omega * t + phase)
    assert np.all(np.abs(x - y) <= w / 2 + 1e-14)


def test_play_operator_holds_between_the_peaks():
    # A > w/2: after the first peak the output holds at +-(A - w/2) until the input has
    # turned by w, then follows it at the distance w/2
    A, omega, w = 1.0, 1.0, 0.6
    t = np.linspace(0, 20, 20001)
    y = H.play_sine(t, A, omega, w)
    late = t > math.pi / 2
    assert y[late].max() == pytest.approx(A - w / 2, abs=1e-15)
    assert y[late].min() == pytest.approx(-(A - w / 2), abs=1e-8)
    # holding at the top from the peak until x = A - w
    t_peak, t_release = math.pi / 2, math.pi - math.asin(A - w)
    hold = (t > t_peak) & (t < t_release)
    assert np.all(y[hold] == A - w / 2)
    follow = (t > t_release + 1e-3) & (t < 3 * math.pi / 2)
    np.testing.assert_allclose(y[follow], np.sin(t[follow]) + w / 2, atol=1e-15)


# g. impacts across a backlash gap ------------------------------------------------------------

@pytest.mark.parametrize("e", [1.0, 0.7, 0.0])
@pytest.mark.parametrize("ratio", [1.0, 2.0])
def test_backlash_impact_energy_accounting(e, ratio):
    # Newton's law: J1 w1 + J2 w2 / N conserved, u = w1 - N w2 reversed and scaled by e,
    # kinetic energy lost (1 - e^2) mu u^2 / 2
    J1, J2, w1, w2 = 1.0, 3.0, 2.0, -1.0
    a1, a2, lost = H.backlash_impact(J1, J2, w1, w2, e, ratio)
    assert J1 * a1 + J2 * a2 / ratio == pytest.approx(J1 * w1 + J2 * w2 / ratio, rel=1e-14)
    assert a1 - ratio * a2 == pytest.approx(-e * (w1 - ratio * w2), abs=1e-14)
    ke_before = (J1 * w1**2 + J2 * w2**2) / 2
    ke_after = (J1 * a1**2 + J2 * a2**2) / 2
    assert ke_before - ke_after == pytest.approx(lost, abs=1e-13)
    if e == 1.0:
        assert lost == 0.0


def test_backlash_impact_is_the_limit_of_a_spring_damper_contact():
    # a linear Kelvin-Voigt contact of stiffness K and damping C acting while the gap is
    # closed, integrated through one contact in SciPy, returns the separation velocity
    # -e u with e = exp(-zeta pi / sqrt(1 - zeta^2)), zeta = C / (2 sqrt(K mu)); the
    # post-contact velocities must equal backlash_impact's for that e
    J1, J2, N, K, C = 1.0, 3.0, 2.0, 1e6, 50.0
    mu = 1 / (1 / J1 + N**2 / J2)
    zeta = C / (2 * math.sqrt(K * mu))
    e = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    w1, w2 = 2.0, -1.0  # u = 4 > 0 closes the gap delta = th1 - N th2

    def rhs(t, y):
        delta, d_delta = y[0] - N * y[1], y[2] - N * y[3]
        f = K * delta + C * d_delta  # contact force, allowed to pull until delta = 0
        return [y[2], y[3], -f / J1, N * f / J2]

    sep = lambda t, y: y[0] - N * y[1]  # noqa: E731
    sep.terminal, sep.direction = True, -1
    sol = solve_ivp(rhs, (0, 1.0), [0, 0, w1, w2], method="DOP853", rtol=1e-12, atol=1e-15,
                    events=sep)
    a1, a2, _ = H.backlash_impact(J1, J2, w1, w2, e, N)
    np.testing.assert_allclose(sol.y[2:, -1], [a1, a2], rtol=1e-8)


GEAR = dict(J1=1.0, J2=2.0, N=1.5, gap=0.2, k2=4.0, T0=1.0, Omega=1.3)


def _gear_run(e, t_end=30.0):
    g = GEAR
    return H.gear_backlash_reference(g["J1"], g["J2"], g["N"], g["gap"], e, g["T0"],
                                     g["Omega"], g["k2"], [0.0, 0.0], t_end)


def _free_flight(y, ta, t):
    # closed form between contacts: J1 w1' = T0 sin(Omega t), J2 w2' = -k2 th2
    g = GEAR
    tau, Om = t - ta, g["Omega"]
    c = g["T0"] / (g["J1"] * Om)
    th1 = y[0] + y[2] * tau + c * (tau * math.cos(Om * ta)
                                   - (math.sin(Om * t) - math.sin(Om * ta)) / Om)
    w1 = y[2] + c * (math.cos(Om * ta) - math.cos(Om * t))
    wn = math.sqrt(g["k2"] / g["J2"])
    th2 = y[1] * math.cos(wn * tau) + y[3] / wn * math.sin(wn * tau)
    w2 = -y[1] * wn * math.sin(wn * tau) + y[3] * math.cos(wn * tau)
    return np.array([th1, th2, w1, w2])


@pytest.mark.parametrize("e", [1.0, 0.7, 0.0])
def test_gear_backlash_energy_ledger(e):
    # stored energy changes by the drive's work minus the impact losses; with e = 1 there
    # are none (every impact conserves kinetic energy), with e < 1 each impact loses
    # (1 - e^2) mu u^2 / 2, measured here from the states just before and after it
    g = GEAR
    run = _gear_run(e)
    mu = 1 / (1 / g["J1"] + g["N"] ** 2 / g["J2"])
    impacts = [entry for entry in run.log if entry[1] in ("impact", "lock")]
    assert len(impacts) >= 5
    for _, label, before, after in impacts:
        drop = H.gear_energy(g["J1"], g["J2"], g["k2"], before) \
            - H.gear_energy(g["J1"], g["J2"], g["k2"], after)
        u = before[2] - g["N"] * before[3]
        e_k = 0.0 if label == "lock" else e
        assert drop == pytest.approx((1 - e_k**2) * mu * u**2 / 2, abs=1e-13)
    if e == 1.0:
        assert all(lost == 0.0 for _, lost in run.losses)
    t = np.linspace(0, 30.0, 3001)
    y = run(t)
    stored = H.gear_energy(g["J1"], g["J2"], g["k2"], y)
    lost = np.array([math.fsum(d for tt, d in run.losses if tt <= ti) for ti in t])
    np.testing.assert_allclose(stored - stored[0] + lost, y[4], atol=TOL)
    assert np.all(np.abs(y[0] - g["N"] * y[1]) <= g["gap"] / 2 + 1e-12)


@pytest.mark.parametrize("e", [1.0, 0.7])
def test_gear_backlash_flights_match_the_closed_form(e):
    # between contacts the two inertias move freely (J1 under the drive, J2 on its spring):
    # the closed-form flight from each post-impact state reaches the next pre-impact state,
    # at a gap variable of exactly +-gap/2
    g = GEAR
    run = _gear_run(e)
    checked = 0
    for (ta, lab_a, _, after), (tb, _, before, _) in zip(run.log[:-1], run.log[1:]):
        if lab_a != "impact":
            continue
        y = _free_flight(after, ta, tb)
        np.testing.assert_allclose(y, before[:4], atol=TOL)
        assert abs(abs(y[0] - g["N"] * y[1]) - g["gap"] / 2) < 1e-9
        checked += 1
    assert checked >= 10

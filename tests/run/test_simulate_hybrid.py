"""Issue 8's correctness targets: dynsim's hybrid simulation (Filippov sliding, stick/slip
friction, relays, unilateral contacts and impacts) against independent references.

The references are tests/references/hybrid.py (closed forms and hand-switched SciPy runs,
each checked there against the other) and, for cases it does not cover, small hand-switched
SciPy runs written here on its ``run_modes`` driver. Every test states the physical fact it
checks. Tests marked ``xfail(strict=True)`` are defects found while writing these (each
reason says what is wrong): they fail today and are to pass once fixed.

Models are built once per module (``lru_cache``): most of the cost is compiling them.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import METHODS
from tests.references import hybrid as H

t = ds.t
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _times(res, prefix: str) -> np.ndarray:
    return np.array([e.t for e in res.events if e.name.startswith(prefix)])


def _stuck(v):
    return sp.Piecewise((1, sp.Eq(v, 0)), (0, True))


# ---------------------------------------------------------------------------------------------
# models (parameters symbolic, so that one compiled model serves every case)
# ---------------------------------------------------------------------------------------------

m, k, Fc, Fs, c, b, vs = ds.parameters("m k F_c F_s c b v_s")
x = ds.coordinates("x")
v = x.diff(t)


@lru_cache
def coulomb_spring_mass():
    """m x'' = -k x - F(x'), static + Coulomb friction; outputs the friction force."""
    fr = ds.friction(v, Fc=Fc, Fs=Fs)
    return ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - fr)], [x]).equations().state_space(
        outputs={"fr": fr, "stuck": _stuck(v)})


@lru_cache
def belt_oscillator():
    """m x'' = -k x - F(x' - v_b), v_b an input, viscous part b."""
    vb = ds.inputs("v_b")
    fr = ds.friction(v - vb, Fc=Fc, Fs=Fs, viscous=b)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - fr)], [x]).equations().state_space(
        outputs={"fr": fr, "stuck": _stuck(v - vb)})
    return ss, vb


@lru_cache
def pushed_block(stribeck: bool = False):
    """m x'' = F - friction, F an input; Stribeck law with delta = 1 if ``stribeck``."""
    F = ds.inputs("F")
    fr = (ds.friction(v, Fc=Fc, Fs=Fs, viscous=b, stribeck_velocity=vs, delta=1) if stribeck
          else ds.friction(v, Fc=Fc, Fs=Fs))
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), F - fr)], [x]).equations().state_space(
        outputs={"fr": fr, "stuck": _stuck(v)})
    return ss, F


@lru_cache
def ramp_block():
    """m x'' = c t - F(x'): the push grows with t itself."""
    fr = ds.friction(v, Fc=Fc, Fs=Fs)
    return ds.Newton([sp.Eq(m * x.diff(t, 2), c * t - fr)], [x]).equations().state_space(
        outputs={"fr": fr, "stuck": _stuck(v)})


@lru_cache
def bouncing_ball(e: float):
    """A ball on a floor: z measured downward (gravity pulls toward +z), floor at z = 0."""
    M, g = ds.parameters("M g")
    net = ds.Network("ball").add(ds.Mass(M, "z", gravity=g),
                                 ds.Stop("z", upper=0, restitution=e, name="floor"))
    return net.state_space(outputs=["floor.force", "floor.gap_upper"]), M, g


# ---------------------------------------------------------------------------------------------
# a. spring-mass with Coulomb friction released from rest
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_coulomb_spring_mass_loses_2Fc_over_k_per_half_cycle_and_sticks_for_good(method):
    # m x'' = -k x - Fc sign(x'): each half cycle is a harmonic arc about +-Fc/k, so the
    # amplitude falls by 2 Fc/k; the mass sticks at the first turning point inside
    # |x| <= Fs/k (here -0.1 after nine half cycles) and stays there: one sign switch per
    # reversal, a single "slide on" event, no chatter and no Zeno stop
    M_, K_, FC, FS = 1.0, 1.0, 0.05, 0.12
    cf = H.CoulombOscillator(M_, K_, FC, FS, 1.0)
    ss = coulomb_spring_mass()
    p = {m: M_, k: K_, Fc: FC, Fs: FS}
    res = ss.simulate(40.0, x0={x: 1.0, v: 0.0}, params=p, method=method, **TIGHT)
    assert res.status == "ok" and res.t[-1] == 40.0
    assert [e.name for e in res.events] == ["slide on x_dot = 0"]
    assert res.events[0].t == pytest.approx(cf.t_stick, abs=1e-8)
    assert len(res.switches) == cf.half_cycles - 1  # the reversals between the sticks
    np.testing.assert_allclose([s.before["x"] for s in res.switches], cf.turning[1:-1],
                               atol=1e-8)
    # the amplitude falls by 2 Fc/k per half cycle
    np.testing.assert_allclose(-np.diff(np.abs([s.before["x"] for s in res.switches])),
                               2 * FC / K_, atol=1e-8)
    grid = np.linspace(0, 40, 801)
    dense = ss.simulate(40.0, x0={x: 1.0, v: 0.0}, params=p, method=method, t_eval=grid,
                        **TIGHT)
    np.testing.assert_allclose(dense["x"], cf.x(grid), atol=1e-8)
    np.testing.assert_allclose(dense["x_dot"], cf.v(grid), atol=1e-8)
    # after the stick it stays at x_stick (to the last bits: see the exactness test below)
    after = res.t >= res.events[0].t
    assert np.all(np.abs(res["x"][after] - cf.x_stick) < 1e-8)
    assert np.ptp(res["x"][after]) <= 1e-15
    assert np.all(np.abs(res["x_dot"][after]) <= 1e-15)


@pytest.mark.parametrize("X0, V0, FC, FS", [(-0.7, 0.0, 0.06, 0.06), (-0.3, 0.8, 0.08, 0.2)])
def test_coulomb_spring_mass_matches_the_hand_switched_scipy_run(X0, V0, FC, FS):
    # the event-driven SciPy reference (DOP853, rtol 1e-10, modes switched by hand): plain
    # Coulomb friction (Fs = Fc) from rest at -0.7, and static + Coulomb thrown at v0 = 0.8;
    # both stick within the run
    M_, K_ = 2.0, 3.0
    ref = H.coulomb_oscillator_reference(M_, K_, FC, FS, X0, V0, 60.0)
    assert ref.log[-1][1] == "stick"
    grid = np.linspace(0, 60, 1201)
    res = coulomb_spring_mass().simulate(60.0, x0={x: X0, v: V0}, t_eval=grid,
                                         params={m: M_, k: K_, Fc: FC, Fs: FS}, **TIGHT)
    np.testing.assert_allclose(res["x"], ref(grid)[0], atol=1e-8)
    np.testing.assert_allclose(res["x_dot"], ref(grid)[1], atol=1e-8)


@pytest.mark.parametrize("method", ["RK45", "Radau"])
def test_stuck_friction_force_output_is_the_force_that_holds_the_spring(method):
    # released inside the stick band (|k x0| <= Fs) the spring cannot overcome static
    # friction: x stays at x0, the friction force is exactly what holds it, -k x0 (the
    # body feels -F = +k x0 against the spring's -k x0), and "stuck" reads 1 all along
    ss = coulomb_spring_mass()
    grid = np.linspace(0, 20, 41)
    res = ss.simulate(20.0, x0={x: 0.15, v: 0.0}, params={m: 1.0, k: 2.0, Fc: 0.1, Fs: 0.4},
                      method=method, t_eval=grid, **TIGHT)
    assert np.all(res["x"] == 0.15) and np.all(res["x_dot"] == 0.0)
    np.testing.assert_allclose(res["fr"], -2.0 * 0.15, rtol=1e-14)
    assert np.all(res["stuck"] == 1.0)
    assert res.events == [] and res.switches == []


def test_coulomb_mass_stays_bit_for_bit_where_it_sticks_with_dop853():
    # the issue asks "sticks ... and stays there exactly": on the surface v = 0 the
    # equivalent dynamics are x' = 0, v' = 0, so nothing may change the state
    res = coulomb_spring_mass().simulate(60.0, x0={x: 1.0, v: 0.0}, method="DOP853",
                                         params={m: 1.0, k: 1.0, Fc: 0.05, Fs: 0.12}, **TIGHT)
    # from the state after the event (the point before it is the left limit, recorded too)
    after = slice(int(np.flatnonzero(res.t == res.events[0].t)[-1]), None)
    assert np.ptp(res["x"][after]) == 0.0 and np.all(res["x_dot"][after] == 0.0)


# ---------------------------------------------------------------------------------------------
# b. mass on a moving belt: the stick-slip oscillator
# ---------------------------------------------------------------------------------------------

BELTS = [  # m, k, Fc, Fs, vb  (as in the references' own checks)
    (1.0, 1.0, 0.5, 1.0, 0.2),
    (0.5, 2.0, 0.3, 0.9, 0.7),
    (2.0, 5.0, 0.1, 1.0, 1.5),  # (Fc = 0 re-sticks with the spring at exactly Fs: see
]                               # test_push_of_exactly_the_static_level_does_not_break_away)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
@pytest.mark.parametrize("M_, K_, FC, FS, VB", BELTS)
def test_belt_stick_slip_period_and_stick_fraction_match_the_closed_form(M_, K_, FC, FS, VB,
                                                                         method):
    # stuck, the mass rides with the belt from (2Fc - Fs)/k to Fs/k; slipping, it is a
    # harmonic arc about Fc/k back to v = vb: T = 2 (Fs - Fc)/(k vb) + (2 pi - 2 theta)/w
    cf = H.BeltLimitCycle(M_, K_, FC, FS, VB)
    ss, vb = belt_oscillator()
    t_end = 10.5 * cf.period
    res = ss.simulate(t_end, x0={x: 0.0, v: VB}, inputs={vb: VB}, method=method,
                      params={m: M_, k: K_, Fc: FC, Fs: FS, b: 0.0}, **TIGHT)
    assert res.status == "ok"
    assert {e.name for e in res.events} == {"slide on v_b - x_dot = 0",
                                            "leave v_b - x_dot = 0"}
    starts, breaks = _times(res, "slide on"), _times(res, "leave")
    period, frac, n = H.cycle_statistics(starts, breaks)
    assert n == 9
    assert period == pytest.approx(cf.period, abs=1e-8)
    assert frac == pytest.approx(cf.stick_fraction, abs=1e-8)
    # break-away at Fs/k, re-stick at (2 Fc - Fs)/k
    np.testing.assert_allclose([e.before["x"] for e in res.events if e.name.startswith("leave")],
                               cf.x_break, atol=1e-9)
    np.testing.assert_allclose([e.after["x"] for e in res.events
                                if e.name.startswith("slide")], cf.x_stick, atol=1e-8)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
@pytest.mark.parametrize("visc", [0.0, 0.05])
def test_belt_trajectory_matches_the_event_driven_scipy_reference(visc, method):
    # the hand-switched SciPy run (both at rtol 1e-10), with and without a viscous part
    # b v_rel (which leaves the break-away at Fs/k: v_rel = 0 while stuck)
    M_, K_, FC, FS, VB = 1.0, 1.0, 0.5, 1.0, 0.2
    ss, vb = belt_oscillator()
    ref = H.belt_reference(M_, K_, FC, FS, VB, -0.1, VB, 40.0, b=visc)
    grid = np.linspace(0, 40, 2001)
    res = ss.simulate(40.0, x0={x: -0.1, v: VB}, inputs={vb: VB}, t_eval=grid, method=method,
                      params={m: M_, k: K_, Fc: FC, Fs: FS, b: visc}, **TIGHT)
    np.testing.assert_allclose(res["x"], ref(grid)[0], rtol=1e-10, atol=2e-9)
    np.testing.assert_allclose(res["x_dot"], ref(grid)[1], rtol=1e-10, atol=2e-9)
    # stuck exactly where the reference is in its stick mode, holding -k x
    stick = np.zeros(grid.size, bool)
    for seg in ref.segments:
        if seg.mode == ("stick",):
            stick |= (grid > seg.t0 + 1e-6) & (grid < seg.t1 - 1e-6)
    assert stick.any()
    assert np.all(res["stuck"][stick] == 1.0)
    np.testing.assert_allclose(res["fr"][stick], -K_ * res["x"][stick], atol=1e-12)


@pytest.mark.parametrize("x0", [1.5, -1.5])
def test_belt_start_riding_outside_the_stick_band_slips_at_once(x0):
    # v = vb at t = 0 but |k x0| > Fs: static friction cannot hold the spring, so it slips
    # from the start (the reference's first mode), then joins the stick-slip cycle
    ss, vb = belt_oscillator()
    grid = np.linspace(0, 20, 401)
    res = ss.simulate(20.0, x0={x: x0, v: 0.2}, inputs={vb: 0.2}, t_eval=grid,
                      params={m: 1.0, k: 1.0, Fc: 0.5, Fs: 1.0, b: 0.0}, **TIGHT)
    ref = H.belt_reference(1.0, 1.0, 0.5, 1.0, 0.2, x0, 0.2, 20.0)
    np.testing.assert_allclose(res["x"], ref(grid)[0], atol=2e-9)
    assert res["stuck"][1] == 0.0


def test_belt_with_a_stribeck_curve_matches_the_hand_switched_scipy_run():
    # F = sign(v_rel) (Fc + (Fs - Fc) exp(-(v_rel/vs)^2)) (delta = 2): the friction falls
    # with the sliding speed, yet stick still lasts while |k x| <= Fs; reference: SciPy with
    # the sign held per slip mode
    M_, K_, FC, FS, VB, VS = 1.0, 1.0, 0.5, 1.0, 0.2, 0.1
    vb = ds.inputs("v_b")
    fr = ds.friction(v - vb, Fc=Fc, Fs=Fs, stribeck_velocity=vs)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - fr)], [x]).equations().state_space()

    def law(mode):
        if mode[0] == "stick":
            up = H._ev(lambda tt, y: K_ * y[0] - FS, 1.0)
            down = H._ev(lambda tt, y: K_ * y[0] + FS, -1.0)
            return ((lambda tt, y: [VB, 0.0]), [up, down],
                    lambda i, tt, y: (("slip", -np.sign(y[0])), np.array([y[0], VB]), "break"))
        s = mode[1]

        def jump(i, tt, y):
            if abs(K_ * y[0]) <= FS:
                return ("stick",), np.array([y[0], VB]), "stick"
            return ("slip", -np.sign(y[0])), np.array([y[0], VB]), "reverse"

        def rhs(tt, y):
            w = y[1] - VB
            return [y[1], (-K_ * y[0] - s * (FC + (FS - FC) * np.exp(-(w / VS) ** 2))) / M_]

        return rhs, [H._ev(lambda tt, y: y[1] - VB, -s)], jump

    ref = H.run_modes(law, ("stick",), [0.0, VB], (0.0, 30.0))
    assert len(ref.times("stick")) >= 3
    grid = np.linspace(0, 30, 601)
    res = ss.simulate(30.0, x0={x: 0.0, v: VB}, inputs={vb: VB}, t_eval=grid,
                      params={m: M_, k: K_, Fc: FC, Fs: FS, vs: VS}, **TIGHT)
    np.testing.assert_allclose(res["x"], ref(grid)[0], atol=2e-9)


def test_belt_speed_changing_smoothly_is_followed_while_stuck():
    # v_b(t) = 0.3 + 0.2 sin(pi t / 2): while stuck the mass moves with the belt (x' = v_b)
    # and friction holds F = -k x - m v_b' (it must also accelerate the mass); it breaks
    # away when |F| exceeds Fs. Reference: hand-switched SciPy run with that holding law
    M_, K_, FC, FS = 1.0, 1.0, 0.5, 1.0
    A0, A1, W = 0.3, 0.2, math.pi / 2

    def vbf(tt):
        return A0 + A1 * np.sin(W * tt)

    def dvb(tt):
        return A1 * W * np.cos(W * tt)

    def law(mode):
        if mode[0] == "stick":
            def hold(tt, y):
                return -K_ * y[0] - M_ * dvb(tt)
            up = H._ev(lambda tt, y: hold(tt, y) - FS, 1.0)
            down = H._ev(lambda tt, y: hold(tt, y) + FS, -1.0)
            return ((lambda tt, y: [vbf(tt), dvb(tt)]), [up, down],
                    lambda i, tt, y: (("slip", (1.0, -1.0)[i]), np.array([y[0], vbf(tt)]),
                                      "break"))
        s = mode[1]

        def jump(i, tt, y):
            hold = -K_ * y[0] - M_ * dvb(tt)
            if abs(hold) <= FS:
                return ("stick",), np.array([y[0], vbf(tt)]), "stick"
            return ("slip", float(np.sign(hold))), np.array([y[0], vbf(tt)]), "reverse"

        return ((lambda tt, y: [y[1], (-K_ * y[0] - FC * s) / M_]),
                [H._ev(lambda tt, y: y[1] - vbf(tt), -s)], jump)

    ref = H.run_modes(law, ("stick",), [0.0, A0], (0.0, 30.0), max_step=0.05)
    assert len(ref.times("break")) >= 3
    ss, vb = belt_oscillator()
    grid = np.linspace(0, 30, 3001)
    sig = ds.signals.constant(A0) + ds.signals.sine(A1, W / (2 * math.pi))
    kw = dict(x0={x: 0.0, v: A0}, inputs={vb: sig}, params={m: M_, k: K_, Fc: FC, Fs: FS, b: 0},
              **TIGHT)
    res = ss.simulate(30.0, t_eval=grid, **kw)
    np.testing.assert_allclose(res["x"], ref(grid)[0], atol=2e-9)
    np.testing.assert_allclose(_times(ss.simulate(30.0, **kw), "leave"), ref.times("break"),
                               atol=1e-8)
    stuck = res["stuck"] == 1.0
    np.testing.assert_allclose(res["x_dot"][stuck], vbf(grid[stuck]), atol=1e-9)
    np.testing.assert_allclose(res["fr"][stuck], -K_ * res["x"][stuck] - M_ * dvb(grid[stuck]),
                               atol=1e-9)


def test_belt_speed_step_while_stuck_makes_the_mass_slip():
    # stuck on a belt at 0.2, the belt jumps to 0.5 at t = 1: friction is finite, so the
    # mass keeps its velocity 0.2 and slips (v_rel = -0.3); its slip arc about Fc/k never
    # reaches 0.5 again, so it slips for good (reference: SciPy runs before and after)
    M_, K_, FC, FS = 1.0, 1.0, 0.5, 1.0
    ss, vb = belt_oscillator()
    sig = ds.signals.constant(0.2) + ds.signals.step(0.3, at=1.0)
    grid = np.linspace(0, 20, 401)
    res = ss.simulate(20.0, x0={x: 0.0, v: 0.2}, inputs={vb: sig}, t_eval=grid,
                      params={m: M_, k: K_, Fc: FC, Fs: FS, b: 0.0}, **TIGHT)
    before = H.belt_reference(M_, K_, FC, FS, 0.2, 0.0, 0.2, 1.0)
    x1, v1 = before(1.0)[:, 0]
    after = H.belt_reference(M_, K_, FC, FS, 0.5, x1, v1, 19.0)
    assert after.log == []  # slips for good
    expect = np.where(grid <= 1.0, before(np.minimum(grid, 1.0))[0],
                      after(np.maximum(grid - 1.0, 0.0))[0])
    np.testing.assert_allclose(res["x"], expect, atol=1e-8)
    assert np.all(res["stuck"][grid > 1.0] == 0.0)


# ---------------------------------------------------------------------------------------------
# c. block under a ramp force; force steps while stuck; the break-away boundary
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_ramp_force_breaks_away_exactly_at_Fs_over_c(method):
    # m x'' = c t - F: the holding force c t stays within Fs until t_b = Fs/c, so x is
    # constant before; then kinetic friction Fc acts (closed form RampBreakaway)
    M_, C, FC, FS, X0 = 2.0, 0.5, 0.3, 0.8, 0.25
    cf = H.RampBreakaway(M_, C, FC, FS, X0)
    res = ramp_block().simulate(4.0, x0={x: X0, v: 0.0}, method=method,
                                params={m: M_, c: C, Fc: FC, Fs: FS}, **TIGHT)
    assert [e.name for e in res.events] == ["leave x_dot = 0"]
    assert res.events[0].t == pytest.approx(cf.t_break, rel=1e-14)
    pre = res.t < cf.t_break
    assert pre.sum() >= 3
    np.testing.assert_allclose(res["x"][pre], X0, rtol=0, atol=4 * np.spacing(X0))
    assert np.all(np.abs(res["x_dot"][pre]) <= 1e-15)
    # during the stick friction is what holds the push, c t; then Fc
    np.testing.assert_allclose(res["fr"][pre], C * res.t[pre], atol=1e-15)
    slip = res.t > res.events[0].t
    assert np.all(res["stuck"][pre] == 1.0) and np.all(res["stuck"][slip] == 0)
    np.testing.assert_allclose(res["fr"][slip], FC, rtol=1e-15)
    np.testing.assert_allclose(res["x"], cf.x(res.t), atol=1e-12)
    np.testing.assert_allclose(res["x_dot"], cf.v(res.t), atol=1e-12)


def test_ramp_matches_the_hand_switched_scipy_run():
    M_, C, FC, FS, X0 = 1.0, 2.0, 0.2, 0.6, -0.4
    ref = H.ramp_reference(M_, C, FC, FS, X0, 3.0)
    grid = np.linspace(0, 3, 301)
    res = ramp_block().simulate(3.0, x0={x: X0, v: 0.0}, t_eval=grid,
                                params={m: M_, c: C, Fc: FC, Fs: FS}, **TIGHT)
    np.testing.assert_allclose(res["x"], ref(grid)[0], atol=1e-9)


@pytest.mark.parametrize("stribeck", [False, True])
def test_force_step_below_the_static_level_keeps_the_block_stuck(stribeck):
    # at rest, a push of 0.6 < Fs = 0.8 from t = 1 on cannot move it: x = 0 exactly, the
    # friction force equals the push (0 before the step), stuck all along -- for the
    # classic static + Coulomb law and for the notes' Stribeck law (delta = 1) alike
    ss, F = pushed_block(stribeck)
    grid = np.linspace(0, 3, 31)
    p = {m: 1.0, Fc: 0.5, Fs: 0.8, **({b: 0.2, vs: 0.1} if stribeck else {})}
    res = ss.simulate(3.0, x0={x: 0.0, v: 0.0}, inputs={F: ds.signals.step(0.6, at=1.0)},
                      params=p, t_eval=grid, **TIGHT)
    assert np.all(res["x"] == 0.0) and np.all(res["stuck"] == 1.0)
    np.testing.assert_allclose(res["fr"], np.where(grid >= 1.0, 0.6, 0.0), atol=1e-15)


def test_force_step_above_the_static_level_breaks_away_at_the_step_stribeck():
    # a push of 0.9 > Fs from t = 1: it breaks away at once, then follows
    # m v' = 0.9 - (Fc + (Fs - Fc) e^(-|v|/vs)) - b v (the notes' law, delta = 1),
    # integrated here by SciPy from (x, v) = (0, 0+) at t = 1
    from scipy.integrate import solve_ivp

    ss, F = pushed_block(True)
    P = {m: 1.0, Fc: 0.5, Fs: 0.8, b: 0.2, vs: 0.1}
    kw = dict(x0={x: 0.0, v: 0.0}, inputs={F: ds.signals.step(0.9, at=1.0)}, params=P, **TIGHT)
    res = ss.simulate(4.0, **kw)
    assert [(e.name, e.t) for e in res.events] == [("leave x_dot = 0", 1.0)]
    sol = solve_ivp(lambda tt, y: [y[1], 0.9 - (0.5 + 0.3 * np.exp(-y[1] / 0.1)) - 0.2 * y[1]],
                    (1.0, 4.0), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    grid = np.linspace(1.0, 4.0, 61)
    dense = ss.simulate(4.0, t_eval=grid, **kw)
    np.testing.assert_allclose(dense["x"], sol.sol(grid)[0], atol=1e-9)
    np.testing.assert_allclose(dense["x_dot"], sol.sol(grid)[1], atol=1e-9)
    # the slip friction force is the Stribeck curve at the sliding speed
    w = dense["x_dot"][1:]
    np.testing.assert_allclose(dense["fr"][1:], 0.5 + 0.3 * np.exp(-w / 0.1) + 0.2 * w,
                               atol=1e-12)


def test_stribeck_block_reaches_the_steady_speed_where_push_equals_friction():
    # the notes' law (k1 - k2 e^(-k3 |v|)) sgn v + B v with k1 = Fc = 0.5, k2 = Fc - Fs =
    # -0.3, k3 = 1/vs = 5, B = 0.2 (delta = 1) under a push F = 1: sliding from v = 0.05 the
    # block settles at the speed where push and friction balance,
    # 1 = 0.5 + 0.3 e^(-v/0.2) + 0.2 v
    from scipy.optimize import brentq

    ss, F = pushed_block(True)
    res = ss.simulate(200.0, x0={x: 0.0, v: 0.05}, inputs={F: 1.0},
                      params={m: 1.0, Fc: 0.5, Fs: 0.8, b: 0.2, vs: 0.2}, **TIGHT)
    v_ss = brentq(lambda w: 1.0 - (0.5 + 0.3 * np.exp(-w / 0.2) + 0.2 * w), 1e-9, 100)
    assert res["x_dot"][-1] == pytest.approx(v_ss, abs=1e-8)


@pytest.mark.parametrize("push", [0.8, -0.8, "step"])
def test_push_of_exactly_the_static_level_does_not_break_away(push):
    # the stick band is closed: |F| <= Fs holds (Modelica's PartialFriction starts sliding
    # only when the force exceeds the static level), so F = +-Fs keeps it stuck
    ss, F = pushed_block(False)
    sig = ds.signals.step(0.8, at=1.0) if push == "step" else push
    res = ss.simulate(3.0, x0={x: 0.0, v: 0.0}, inputs={F: sig},
                      params={m: 1.0, Fc: 0.5, Fs: 0.8}, **TIGHT)
    assert np.all(res["x"] == 0.0) and res["stuck"][-1] == 1.0


def test_stribeck_push_of_exactly_the_static_level_reports_stuck():
    ss, F = pushed_block(True)
    res = ss.simulate(3.0, x0={x: 0.0, v: 0.0}, inputs={F: ds.signals.step(0.8, at=1.0)},
                      params={m: 1.0, Fc: 0.5, Fs: 0.8, b: 0.2, vs: 0.1}, **TIGHT)
    assert np.all(res["x"] == 0.0)
    assert res.events == [] and np.all(res["stuck"] == 1.0)


def test_event_reset_kicking_a_stuck_block_makes_it_slide_and_stop_again():
    # stuck under F = 0.3 < Fs = 0.8; at t = 1 a reset sets v = 1: it slides, kinetic
    # friction Fc = 0.5 against the push decelerates it at 0.2, so it stops at t = 6 after
    # 2.5 and sticks again (|F| <= Fs)
    ss, F = pushed_block(False)
    kick = ds.Event(t - 1, direction=1, reset={v: 1.0})
    res = ss.simulate(8.0, x0={x: 0.0, v: 0.0}, inputs={F: 0.3}, events=[kick],
                      params={m: 1.0, Fc: 0.5, Fs: 0.8}, **TIGHT)
    assert res["x"][-1] == pytest.approx(2.5, abs=1e-9)
    assert _times(res, "slide on") == pytest.approx([6.0], abs=1e-9)


def test_event_reset_stopping_a_sliding_block_makes_it_stick():
    # sliding at 2 under F = 0.3; a reset v = 0 at t = 1 leaves it at rest with |F| < Fs:
    # it sticks at x(1) = 2 - 0.1 (deceleration 0.2 before the reset)
    ss, F = pushed_block(False)
    stop = ds.Event(t - 1, direction=1, reset={v: 0.0})
    res = ss.simulate(3.0, x0={x: 0.0, v: 2.0}, inputs={F: 0.3}, events=[stop],
                      params={m: 1.0, Fc: 0.5, Fs: 0.8}, **TIGHT)
    assert res["x"][-1] == pytest.approx(1.9, abs=1e-12) and res["stuck"][-1] == 1.0
    assert [e.name for e in res.events][-1] == "slide on x_dot = 0"


def test_event_reset_moving_a_stuck_mass_out_of_the_band_releases_it():
    # stuck at 0.1 (inside |x| <= Fs/k = 0.12); reset to x = 2 at t = 1: the spring now
    # exceeds Fs and it swings as the Coulomb oscillator released from rest at 2
    ss = coulomb_spring_mass()
    jump = ds.Event(t - 1, direction=1, reset={x: 2.0})
    grid = np.linspace(1.0, 10.0, 91)
    res = ss.simulate(10.0, x0={x: 0.1, v: 0.0}, events=[jump], t_eval=grid,
                      params={m: 1.0, k: 1.0, Fc: 0.05, Fs: 0.12}, **TIGHT)
    cf = H.CoulombOscillator(1.0, 1.0, 0.05, 0.12, 2.0)
    np.testing.assert_allclose(res["x"][1:], cf.x(grid[1:] - 1.0), atol=1e-8)


def test_friction_level_following_a_falling_normal_force_breaks_away_when_it_drops_below():
    # Fc = Fs = mu N(t), N = 2 - t/2 (an input): the push 0.3 is held until mu N = 0.3 at
    # t = 2.8, then m x'' = 0.3 - mu N(t) = (t - 2.8)/4, x = (t - 2.8)^3/24 (Radau; see the
    # xfail below for RK45)
    mu = ds.parameters("mu")
    Nn = ds.inputs("N")
    fr = ds.friction(v, Fc=mu * Nn)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), 0.3 - fr)], [x]).equations().state_space()
    sig = ds.signals.constant(2.0) + ds.signals.ramp(-0.5)
    res = ss.simulate(3.9, x0={x: 0.0, v: 0.0}, inputs={Nn: sig}, params={m: 1.0, mu: 0.5},
                      method="Radau", **TIGHT)
    assert [(e.name, e.t) for e in res.events] == [("leave x_dot = 0", pytest.approx(2.8))]
    assert res["x"][-1] == pytest.approx(1.1**3 / 24, abs=1e-10)


def test_friction_level_vanishing_at_the_end_of_the_run():
    mu = ds.parameters("mu")
    fr = ds.friction(v, Fc=mu * (2 - t / 2))
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), 0.3 - fr)], [x]).equations().state_space()
    res = ss.simulate(4.0, x0={x: 0.0, v: 0.0}, params={m: 1.0, mu: 0.5}, method="RK45",
                      **TIGHT)
    assert res["x"][-1] == pytest.approx(1.2**3 / 24, abs=1e-10)


# ---------------------------------------------------------------------------------------------
# d. relays: hysteresis on an integrator, relay feedback on a lag
# ---------------------------------------------------------------------------------------------

xs = sp.Symbol("x", real=True)


@lru_cache
def relay_integrator(on, off, high, low, initial, gain=2.0):
    u = ds.relay(xs, on=on, off=off, high=high, low=low, initial=initial)
    return ds.StateSpace([-gain * u], [xs], outputs={"u": u})


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
@pytest.mark.parametrize("initial, x0", [("low", 0.0), ("high", 0.0), ("high", 0.7),
                                         ("low", -0.5)])
def test_relay_with_hysteresis_on_an_integrator_is_a_triangle_wave(initial, x0, method):
    # x' = -D relay(x), on = 0.5, off = -0.3: x sweeps the band [off, on] at rate D, a
    # triangle wave of peak-to-peak on - off and period (on - off)(1/high + 1/|low|)/D;
    # the relay starts as ``initial`` unless x0 is already beyond a threshold
    D, ON, OFF = 2.0, 0.5, -0.3
    u0 = 1.0 if x0 >= ON or (initial == "high" and x0 >= OFF) else -1.0
    cf = H.RelayIntegrator(D, ON, OFF, 1.0, -1.0, x0, u0)
    ss = relay_integrator(ON, OFF, 1, -1, initial)
    res = ss.simulate(10.0, x0={xs: x0}, method=method, **TIGHT)
    assert res["u"][0] == u0
    np.testing.assert_allclose([s.t for s in res.switches], cf.switch_times(10.0), atol=1e-10)
    grid = np.linspace(0, 10, 1001)
    dense = ss.simulate(10.0, x0={xs: x0}, t_eval=grid, method=method, **TIGHT)
    np.testing.assert_allclose(dense["x"], cf.x(grid), atol=1e-10)
    late = grid > cf.switch_times(10.0)[0]
    assert dense["x"][late].max() == pytest.approx(ON, abs=1e-10)
    assert dense["x"][late].min() == pytest.approx(OFF, abs=1e-10)
    sw = np.array([s.t for s in res.switches])
    np.testing.assert_allclose(sw[2:] - sw[:-2], cf.period, atol=1e-10)
    assert cf.period == pytest.approx((ON - OFF) * 2 / D, rel=1e-15)


def test_asymmetric_relay_levels_give_unequal_legs():
    # levels high = 2, low = -0.5: falling at 2, rising at 0.5 (D = 1), band [-0.5, 0.5]:
    # period 1/2 + 2 = 2.5
    cf = H.RelayIntegrator(1.0, 0.5, -0.5, 2.0, -0.5, 0.0, -0.5)
    ss = relay_integrator(0.5, -0.5, 2, -0.5, "low", gain=1.0)
    grid = np.linspace(0, 10, 1001)
    res = ss.simulate(10.0, x0={xs: 0.0}, t_eval=grid, **TIGHT)
    np.testing.assert_allclose(res["x"], cf.x(grid), atol=1e-10)
    assert cf.period == 2.5


def test_relay_with_symbolic_thresholds_used_elsewhere_too():
    # thresholds +-h as a parameter (here also an output, so the model knows it)
    h, Dp = ds.parameters("h D")
    u = ds.relay(xs, on=h, off=-h, initial="high")
    ss = ds.StateSpace([-Dp * u], [xs], outputs={"u": u, "h": h})
    cf = H.RelayIntegrator(2.0, 0.4, -0.4, 1.0, -1.0, 0.0, 1.0)
    grid = np.linspace(0, 10, 501)
    res = ss.simulate(10.0, x0={xs: 0.0}, params={h: 0.4, Dp: 2.0}, t_eval=grid, **TIGHT)
    np.testing.assert_allclose(res["x"], cf.x(grid), atol=1e-10)
    assert cf.period == pytest.approx(4 * 0.4 / 2.0)


def test_relays_in_a_batch_and_two_relays_in_one_model():
    # a batch over x0 of x' = -2 relay(x): each member its own triangle wave; and two relays
    # with their own memories, x' = -r1(x), y' = -3 r2(y), each its own closed form
    ss = relay_integrator(0.5, -0.3, 1, -1, "low")
    x0s = np.array([0.0, 0.4, -0.2])
    grid = np.linspace(0, 5, 501)
    res = ss.simulate_batch(5.0, x0={xs: x0s}, t_eval=grid, **TIGHT)
    for i, x0 in enumerate(x0s):
        cf = H.RelayIntegrator(2.0, 0.5, -0.3, 1.0, -1.0, x0, -1.0)
        np.testing.assert_allclose(res["x"][i], cf.x(grid), atol=1e-10)
        far = np.min(np.abs(grid[:, None] - cf.switch_times(5.0)[None, :]), axis=1) > 1e-6
        falling = np.gradient(cf.x(grid)) < 0
        np.testing.assert_array_equal(res["u"][i][far], np.where(falling, 1.0, -1.0)[far])
    y = sp.Symbol("y", real=True)
    u1 = ds.relay(xs, on=0.5, off=-0.5, name="r1")
    u2 = ds.relay(y, on=0.2, off=-0.2, name="r2", initial="high")
    two = ds.StateSpace([-u1, -3 * u2], [xs, y], outputs={"u1": u1, "u2": u2})
    grid = np.linspace(0, 6, 601)
    res = two.simulate(6.0, x0={xs: 0.0, y: 0.0}, t_eval=grid, **TIGHT)
    np.testing.assert_allclose(res["x"], H.RelayIntegrator(1.0, 0.5, -0.5, x0=0.0, u0=-1.0)
                               .x(grid), atol=1e-10)
    np.testing.assert_allclose(res["y"], H.RelayIntegrator(3.0, 0.2, -0.2, x0=0.0, u0=1.0)
                               .x(grid), atol=1e-10)


def test_relay_with_symbolic_thresholds_only_in_the_relay():
    h, Dp = ds.parameters("h D")
    u = ds.relay(xs, on=h, off=-h, initial="high")
    ss = ds.StateSpace([-Dp * u], [xs], outputs={"u": u})
    res = ss.simulate(10.0, x0={xs: 0.0}, params={h: 0.4, Dp: 2.0}, **TIGHT)
    cf = H.RelayIntegrator(2.0, 0.4, -0.4, 1.0, -1.0, 0.0, 1.0)
    np.testing.assert_allclose([s.t for s in res.switches], cf.switch_times(10.0), atol=1e-10)


def test_relay_started_on_its_off_threshold_switches_as_soon_as_x_falls_below():
    # x' = -2 u, initial high at x = off: x falls below off at once, so the relay goes low
    # and the triangle wave starts upward from off (the closed form from u0 = low)
    ss = relay_integrator(0.5, -0.3, 1, -1, "high")
    res = ss.simulate(2.0, x0={xs: -0.3}, **TIGHT)
    cf = H.RelayIntegrator(2.0, 0.5, -0.3, 1.0, -1.0, -0.3, -1.0)
    np.testing.assert_allclose(res["x"], cf.x(res.t), atol=1e-10)


def test_relay_switches_are_named_in_the_users_terms():
    res = relay_integrator(0.5, -0.3, 1, -1, "low").simulate(1.0, x0={xs: 0.0}, **TIGHT)
    assert res.switches and all("m[" not in s.name for s in res.switches)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
@pytest.mark.parametrize("x0, r", [(-0.5, 0.3), (0.9, -0.2)])
def test_relay_feedback_on_a_first_order_lag_slides_on_the_surface(x0, r, method):
    # tau x' = -x + sign(r - x): both sides push x onto r, so it reaches r at
    # tau ln((s - x0)/(s - r)) and slides there (Filippov), the equivalent control
    # sign() -> r holding it; one "slide on" event, no chatter
    tau_, r_ = ds.parameters("tau"), ds.parameters("r", real=True)
    ss = _relay_lag(tau_, r_)
    cf = H.RelayLag(0.7, r, x0)
    res = ss.simulate(5.0, x0={xs: x0}, params={tau_: 0.7, r_: r}, method=method, **TIGHT)
    assert [e.name for e in res.events] == ["slide on r - x = 0"]
    assert res.events[0].t == pytest.approx(cf.t_reach, abs=1e-9)
    np.testing.assert_allclose(res["x"], cf.x(res.t), atol=1e-9)
    after = res.t > cf.t_reach + 1e-6
    np.testing.assert_allclose(res["x"][after], r, atol=1e-14)
    np.testing.assert_allclose(res["u"][after], cf.u_eq, atol=1e-12)
    ref = H.relay_lag_reference(0.7, r, x0, 5.0)
    np.testing.assert_allclose(res["x"], ref(res.t)[0], atol=1e-9)


@lru_cache
def _relay_lag(tau_, r_):
    return ds.StateSpace([(-xs + sp.sign(r_ - xs)) / tau_], [xs],
                         outputs={"u": sp.sign(r_ - xs)})


# ---------------------------------------------------------------------------------------------
# e. bouncing ball
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_bouncing_ball_comes_to_rest_at_the_accumulation_time_and_stays(method):
    # dropped from h = 1 onto a floor with e = 0.8: impacts at T_n accumulating at
    # t1 (1 + e)/(1 - e); from then on it rests on the floor (z = z' = 0), the floor
    # pushing back with m g; Zeno is not an error
    bb = H.BouncingBall(1.0, 0.8, 9.81)
    ss, M, g = bouncing_ball(0.8)
    res = ss.simulate(5.0, x0={"z": -1.0, "z_dot": 0.0}, params={M: 1.0, g: 9.81},
                      method=method, **TIGHT)
    assert res.status == "ok" and res.t[-1] == 5.0
    names = [e.name for e in res.events]
    assert names[-1] == "rest on floor (upper)" and names.count("rest on floor (upper)") == 1
    assert set(names[:-1]) == {"impact floor (upper)"}
    assert res.events[-1].t == pytest.approx(bb.t_rest, abs=1e-9)
    impacts = _times(res, "impact")
    np.testing.assert_allclose(impacts, bb.impact_times(len(impacts)), atol=1e-9)
    # Newton's law at each impact: z'+ = -e z'-
    for e_ in res.events[:-1][:20]:
        assert e_.after["z_dot"] == pytest.approx(-0.8 * e_.before["z_dot"], rel=1e-12)
    after = res.t > bb.t_rest
    assert after.sum() >= 1 and res.t[-1] == 5.0
    assert np.all(np.abs(res["z"][after]) <= 1e-15) and np.all(res["z_dot"][after] == 0.0)
    np.testing.assert_allclose(res["floor.force"][after], -9.81, rtol=1e-14)
    # it never goes through the floor (beyond round-off)
    assert res["z"].max() <= 1e-12


def test_bouncing_ball_on_a_grid_matches_the_closed_form():
    bb = H.BouncingBall(1.0, 0.8, 9.81)
    ss, M, g = bouncing_ball(0.8)
    grid = np.linspace(0, 5, 1001)
    res = ss.simulate(5.0, x0={"z": -1.0, "z_dot": 0.0}, params={M: 1.0, g: 9.81},
                      t_eval=grid, **TIGHT)
    np.testing.assert_allclose(-res["z"], bb.x(grid), atol=1e-9)
    np.testing.assert_allclose(-res["z_dot"], bb.v(grid), atol=1e-7)
    np.testing.assert_allclose(res["floor.force"][grid < bb.t1], 0.0)


@pytest.mark.parametrize("e, t_end", [(0.8, 8.0), (0.5, 6.0)])
def test_bouncing_ball_rests_whatever_the_length_of_the_run(e, t_end):
    bb = H.BouncingBall(1.0, e, 9.81)
    ss, M, g = bouncing_ball(e)
    res = ss.simulate(t_end, x0={"z": -1.0, "z_dot": 0.0}, params={M: 1.0, g: 9.81}, **TIGHT)
    assert res.events[-1].name == "rest on floor (upper)"
    assert res.events[-1].t == pytest.approx(bb.t_rest, abs=1e-8)


def test_bouncing_balls_in_a_batch_rest_at_their_own_accumulation_times():
    # heights 0.5, 1, 2: each member follows its own closed form (rtol 1e-8: the batch's
    # default-length runs avoid the defect of the test above)
    hs = np.array([0.5, 1.0, 2.0])
    ss, M, g = bouncing_ball(0.8)
    grid = np.linspace(0, 8, 401)
    res = ss.simulate_batch(8.0, x0={"z": -hs, "z_dot": 0.0}, params={M: 1.0, g: 9.81},
                            t_eval=grid, rtol=1e-8, atol=1e-10)
    assert list(res.status) == ["ok"] * 3
    for i, h in enumerate(hs):
        bb = H.BouncingBall(h, 0.8, 9.81)
        np.testing.assert_allclose(-res["z"][i], bb.x(grid), atol=1e-6)
        np.testing.assert_allclose(res["floor.force"][i][grid > bb.t_rest + 1e-6], -9.81,
                                   rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# f. gear pair with backlash
# ---------------------------------------------------------------------------------------------

@lru_cache
def gear_pair(e: float, N: float, gap: float):
    J1, J2, k2 = ds.parameters("J1 J2 k2")
    T = ds.inputs("T")
    net = ds.Network("geared").add(
        ds.Inertia(J1, "a"), ds.Inertia(J2, "b"), ds.Torque(T, "a"), ds.TorsionalSpring(k2, "b"),
        ds.Gear(N, "a", "b", backlash=gap, restitution=e, name="g"))
    return net.state_space(outputs=["g.play", "g.torque"]), (J1, J2, k2), T


GEAR = dict(J1=0.5, J2=2.0, k2=4.0, T0=1.0, Om=3.0, N=2.0, gap=0.1)


def _gear_run(e, method, t_eval=None, t_end=10.0):
    G = GEAR
    ss, (J1, J2, k2), T = gear_pair(e, G["N"], G["gap"])
    return ss.simulate(t_end, x0={n: 0.0 for n in ss.state_names},
                       inputs={T: ds.signals.sine(G["T0"], G["Om"] / (2 * math.pi))},
                       params={J1: G["J1"], J2: G["J2"], k2: G["k2"]}, method=method,
                       t_eval=t_eval, **TIGHT)


def _gear_energy(s):
    G = GEAR
    return 0.5 * (G["J1"] * s["a_dot"] ** 2 + G["J2"] * s["b_dot"] ** 2 + G["k2"] * s["b"] ** 2)


def _gear_reference(e, t_end=10.0):
    # the reference's gap variable is th1 - N th2 (at shaft a); dynsim's play is
    # theta_a/N - theta_b (at shaft b): the same contact for gap_ref = N gap
    G = GEAR
    return H.gear_backlash_reference(G["J1"], G["J2"], G["N"], G["N"] * G["gap"], e, G["T0"],
                                     G["Om"], G["k2"], (0.0, 0.0), t_end)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_gear_backlash_elastic_impacts_conserve_energy(method):
    # e = 1: each impact exchanges momentum (J1 w1 + J2 w2/N kept) and keeps the kinetic
    # energy (backlash_impact: loss (1 - e^2) mu u^2/2 = 0); the impact times and the
    # motion are those of the hand-switched SciPy run
    res = _gear_run(1.0, method)
    ref = _gear_reference(1.0)
    impacts = [e for e in res.events if e.name.startswith("impact g")]
    assert len(impacts) == len(ref.log) == 15
    np.testing.assert_allclose([e.t for e in impacts], [lg[0] for lg in ref.log], atol=1e-5)
    for ev in impacts:
        assert _gear_energy(ev.after) == pytest.approx(_gear_energy(ev.before), rel=1e-13)
        w1, w2, lost = H.backlash_impact(GEAR["J1"], GEAR["J2"], ev.before["a_dot"],
                                         ev.before["b_dot"], 1.0, GEAR["N"])
        assert lost == 0.0
        assert ev.after["a_dot"] == pytest.approx(w1, abs=1e-14)
        assert ev.after["b_dot"] == pytest.approx(w2, abs=1e-14)
    grid = np.linspace(0, 10, 501)
    dense = _gear_run(1.0, method, grid)
    np.testing.assert_allclose(dense["a"], ref(grid)[0], atol=1e-6)
    np.testing.assert_allclose(dense["b_dot"], ref(grid)[3], atol=1e-6)
    # the play stays within the gap
    assert np.all(np.abs(dense["g.play"]) <= GEAR["gap"] / 2 + 1e-12)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_gear_backlash_impacts_lose_one_minus_e_squared_of_the_relative_energy(method):
    # e = 0.5: each impact loses (1 - e^2) mu u^2 / 2, mu = 1/(1/J1 + N^2/J2), u = w1 - N w2
    # the closing speed (backlash_impact, Brogliato 4.1), and leaves u+ = -e u-
    e = 0.5
    res = _gear_run(e, method)
    ref = _gear_reference(e)
    impacts = [ev for ev in res.events if ev.name.startswith("impact g")]
    assert len(impacts) == len([lg for lg in ref.log if lg[1] in ("impact", "lock")]) == 23
    for ev in impacts:
        w1, w2, lost = H.backlash_impact(GEAR["J1"], GEAR["J2"], ev.before["a_dot"],
                                         ev.before["b_dot"], e, GEAR["N"])
        assert lost > 0
        assert _gear_energy(ev.before) - _gear_energy(ev.after) == pytest.approx(lost, rel=1e-9)
        assert ev.after["a_dot"] == pytest.approx(w1, abs=1e-14)
        assert ev.after["b_dot"] == pytest.approx(w2, abs=1e-14)
        u_b = ev.before["a_dot"] - GEAR["N"] * ev.before["b_dot"]
        u_a = ev.after["a_dot"] - GEAR["N"] * ev.after["b_dot"]
        assert u_a == pytest.approx(-e * u_b, rel=1e-12)
    grid = np.linspace(0, 10, 501)
    dense = _gear_run(e, method, grid)
    np.testing.assert_allclose(dense["a"], ref(grid)[0], atol=1e-8)
    np.testing.assert_allclose(dense["b_dot"], ref(grid)[3], atol=1e-8)


@pytest.mark.parametrize("method", ["RK45", "Radau"])
def test_gear_backlash_bounces_accumulate_into_contact_and_release(method):
    # e = 0.3: after some impacts the teeth bounces accumulate and they stay in contact
    # (the contact torque pushing), releasing when it would pull; the motion, the rest
    # ("lock") count and the release times are the SciPy reference's (run to 6.2 s)
    res = _gear_run(0.3, method, t_end=6.2)
    ref = _gear_reference(0.3, t_end=6.2)
    names = [e.name.split()[0] for e in res.events]
    assert names.count("rest") == [lg[1] for lg in ref.log].count("lock") == 3
    np.testing.assert_allclose(_times(res, "lift off"), ref.times("release"), atol=1e-8)
    grid = np.linspace(0, 6.2, 311)
    dense = _gear_run(0.3, method, grid, t_end=6.2)
    np.testing.assert_allclose(dense["a"], ref(grid)[0], atol=1e-8)
    np.testing.assert_allclose(dense["b_dot"], ref(grid)[3], atol=1e-8)
    # in contact the play sits at an edge of the gap and the tooth torque is nonzero
    assert np.all(np.abs(dense["g.play"]) <= GEAR["gap"] / 2 + 1e-12)


def test_gear_with_a_contact_spring_leaves_the_load_still_until_the_play_is_taken_up():
    # review row 66's physical backlash: Gear(stiffness=) is a dead-zone spring on the play;
    # J1 = 1 under T = 1 turns as t^2/2 and the load does not move before the play 0.1
    # (half the gap 0.2) closes at t = sqrt(0.2)
    J1, J2, Kc = ds.parameters("J1 J2 K_c")
    T = ds.inputs("T")
    net = ds.Network("gs").add(ds.Inertia(J1, "a"), ds.Inertia(J2, "b"), ds.Torque(T, "a"),
                               ds.Gear(1, "a", "b", backlash=0.2, stiffness=Kc, name="g"))
    ss = net.state_space(outputs=["g.torque"])
    grid = np.linspace(0, 1, 101)
    res = ss.simulate(1.0, x0={n: 0.0 for n in ss.state_names}, inputs={T: 1.0}, t_eval=grid,
                      params={J1: 1.0, J2: 1.0, Kc: 1e3}, **TIGHT)
    before = grid < math.sqrt(0.2)
    assert np.all(res["b"][before] == 0.0) and np.all(res["g.torque"][before] == 0.0)
    np.testing.assert_allclose(res["a"][before], grid[before] ** 2 / 2, atol=1e-12)
    assert res["b"][-1] > 0.01


# ---------------------------------------------------------------------------------------------
# g. cables, slack pulleys, end stops
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("push, expect", [(0.0, "taut"), (-5.0, "taut"), (-20.0, "slack")])
def test_cable_pulls_but_never_pushes(push, expect):
    # a mass hanging (x downward) on a rope of length 1 from the ceiling, pushed up by F:
    # while F < m g the rope holds it (tension m g + F >= 0); pushed harder the rope goes
    # slack and the mass moves under gravity and F alone, x = 1 + (g + F/m) t^2/2
    M, g, L = ds.parameters("M g L")
    F = ds.inputs("F")
    net = ds.Network("rope").add(ds.Mass(M, "x", gravity=g), ds.Cable(L, "x", name="rope"),
                                 ds.Force(F, "x"))
    ss = net.state_space(outputs=["rope.tension", "rope.slack"])
    grid = np.linspace(0, 1, 11)
    res = ss.simulate(1.0, x0={"x": 1.0, "x_dot": 0.0}, inputs={F: push}, t_eval=grid,
                      params={M: 1.0, g: 9.81, L: 1.0}, **TIGHT)
    if expect == "taut":
        assert np.all(res["x"] == 1.0)
        np.testing.assert_allclose(res["rope.tension"], 9.81 + push, rtol=1e-14)
    else:
        np.testing.assert_allclose(res["x"], 1.0 + (9.81 + push) * grid**2 / 2, atol=1e-12)
        assert np.all(res["rope.tension"][1:] == 0.0) and np.all(res["rope.slack"][1:] > 0)


def test_cable_jerked_taut_bounces_by_its_restitution_and_comes_to_rest():
    # dropped from the ceiling (x = 0) on a slack rope of length 1: it falls freely, the rope
    # jerks taut at t1 = sqrt(2/g) with speed g t1 and throws it back at e g t1 (e = 0.5);
    # the jerks accumulate like a ball's bounces at t1 (1 + e)/(1 - e), then it hangs
    M, g, L = ds.parameters("M g L")
    net = ds.Network("rope").add(ds.Mass(M, "x", gravity=g),
                                 ds.Cable(L, "x", restitution=0.5, name="rope"))
    # "rope.slack" (L - x) is asked for so that the model knows L: see the xfail below
    ss = net.state_space(outputs=["rope.tension", "rope.slack"])
    res = ss.simulate(3.0, x0={"x": 0.0, "x_dot": 0.0}, params={M: 1.0, g: 9.81, L: 1.0},
                      **TIGHT)
    bb = H.BouncingBall(1.0, 0.5, 9.81)
    first = res.events[0]
    assert first.name == "impact rope (taut)"
    assert first.t == pytest.approx(bb.t1, abs=1e-10)
    assert first.after["x_dot"] == pytest.approx(-0.5 * 9.81 * bb.t1, rel=1e-9)
    assert res.events[-1].name == "rest on rope (taut)"
    assert res.events[-1].t == pytest.approx(bb.t_rest, abs=1e-6)
    assert res["x"][-1] == pytest.approx(1.0, abs=1e-12)
    assert res["rope.tension"][-1] == pytest.approx(9.81, rel=1e-12)


@pytest.mark.parametrize("part", ["cable length", "stop bound"])
def test_contact_geometry_as_a_parameter_without_an_output_that_holds_it(part):
    # a mass falling (x downward, from rest at 0) onto the end of a rope of length L = 1, or
    # onto a stop at x = L: either way the contact closes at t = sqrt(2 L / g)
    M, g, L = ds.parameters("M g L")
    contact = (ds.Cable(L, "x", name="rope") if part == "cable length"
               else ds.Stop("x", upper=L, name="st"))
    net = ds.Network("drop").add(ds.Mass(M, "x", gravity=g), contact)
    res = net.state_space().simulate(1.0, x0={"x": 0.0, "x_dot": 0.0},
                                     params={M: 1.0, g: 9.81, L: 1.0}, **TIGHT)
    assert res.events[0].t == pytest.approx(math.sqrt(2 / 9.81), abs=1e-10)


@pytest.mark.parametrize("method", ["RK45", "Radau"])
def test_cable_goes_slack_when_its_tension_would_turn_negative(method):
    # hanging on the rope under an upward push growing as c t: the tension m g - c t holds
    # it until t = m g / c, then the rope lifts off and x'' = g - c t / m
    M, g, L = ds.parameters("M g L")
    F = ds.inputs("F")
    net = ds.Network("rope").add(ds.Mass(M, "x", gravity=g), ds.Cable(L, "x", name="rope"),
                                 ds.Force(F, "x"))
    ss = net.state_space(outputs=["rope.tension", "rope.slack"])
    C = 5.0
    tl = 9.81 / C
    res = ss.simulate(4.0, x0={"x": 1.0, "x_dot": 0.0}, inputs={F: ds.signals.ramp(-C)},
                      params={M: 1.0, g: 9.81, L: 1.0}, method=method, **TIGHT)
    assert [e.name for e in res.events] == ["lift off rope (taut)"]
    assert res.events[0].t == pytest.approx(tl, rel=1e-14)
    tt = np.maximum(res.t, tl)
    d = tt - tl
    expect = 1 + 9.81 * d**2 / 2 - C * ((tt**3 - tl**3) / 3 - tl**2 * d) / 2
    np.testing.assert_allclose(res["x"], expect, atol=1e-12)
    pre = res.t < tl
    np.testing.assert_allclose(res["rope.tension"][pre], 9.81 - C * res.t[pre], atol=1e-13)


@pytest.mark.parametrize("reset, t_land", [("z_dot", 1 + 2 * 3 / 9.81),
                                           ("z", 1 + math.sqrt(2 / 9.81))])
def test_event_reset_lifting_a_resting_ball_lets_it_fly_and_land_again(reset, t_land):
    # resting on a plastic floor (e = 0); at t = 1 a reset throws it up at 3 m/s (z' = -3)
    # or lifts it to 1 m (z = -1): it flies under gravity and lands (rests) at t_land
    ss, M, g = bouncing_ball(0.0)
    state = dict(zip(ss.state_names, ss.contract.states))
    ev = ds.Event(t - 1, direction=1, reset={state[reset]: -3.0 if reset == "z_dot" else -1.0})
    res = ss.simulate(3.0, x0={"z": 0.0, "z_dot": 0.0}, params={M: 1.0, g: 9.81}, events=[ev],
                      **TIGHT)
    assert res["z"][-1] == pytest.approx(0.0, abs=1e-12)
    assert _times(res, "impact") == pytest.approx([t_land], abs=1e-9)


@pytest.mark.parametrize("push", [-1.0, 5.0, 20.0])
def test_row43_slack_pulley_rope_does_not_push(push):
    # review row 43: a force f on rope end a over a pulley, a mass M hanging at end b (and a
    # small mass m_a on a, so that the free rope end has a law): pulled (f > 0) the rope is
    # taut, (M + m_a) b'' = M g - f; pushed (f = -1) the rope goes slack and M falls freely,
    # b = g t^2 / 2 (not g + 1/M, as a rope that pushes would give)
    M, g, ma = ds.parameters("M g m_a")
    fa = ds.inputs("f_a")
    net = ds.Network("pulley").add(ds.Mass(ma, "a"), ds.Force(fa, "a"),
                                   ds.Pulley("a", "b", slack=True, name="p"),
                                   ds.Mass(M, "b", gravity=g))
    ss = net.state_space(outputs=["p.tension"])
    res = ss.simulate(1.0, x0={n: 0.0 for n in ss.state_names}, inputs={fa: push},
                      params={M: 1.0, g: 9.81, ma: 0.1}, **TIGHT)
    if push < 0:
        assert res["b"][-1] == pytest.approx(9.81 / 2, rel=1e-12)
        assert res["a"][-1] == pytest.approx(push / 0.1 / 2, rel=1e-12)
        assert res["p.tension"][-1] == 0.0
    else:
        acc = (9.81 - push) / 1.1
        assert res["b"][-1] == pytest.approx(acc / 2, rel=1e-12)
        assert res["a"][-1] == pytest.approx(-acc / 2, rel=1e-12)
        assert res["p.tension"][-1] == pytest.approx(push + 0.1 * acc, rel=1e-12)


@lru_cache
def walls(e: float):
    M = ds.parameters("M")
    F = ds.inputs("F")
    net = ds.Network("walls").add(ds.Mass(M, "z"), ds.Force(F, "z"),
                                  ds.Stop("z", lower=-0.5, upper=1, restitution=e, name="st"))
    return net.state_space(outputs=["st.force", "st.gap_lower", "st.gap_upper"]), M, F


@pytest.mark.slow
@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_stop_with_lower_and_upper_bounds_reflects_the_mass(method):
    # a free mass between walls at -0.5 and 1 with speed 1: e = 1 reflections at 1, 2.5,
    # 4, 5.5, ... (1.5 apart); e = 0.5: speed 1 -> 0.5 -> 0.25, impacts at 1, 4, 10
    ss, M, F = walls(1.0)
    res = ss.simulate(10.0, x0={"z": 0.0, "z_dot": 1.0}, inputs={F: 0.0}, params={M: 2.0},
                      method=method, **TIGHT)
    names = [e.name for e in res.events]
    assert names == ["impact st (upper)", "impact st (lower)"] * 3
    np.testing.assert_allclose([e.t for e in res.events], 1.0 + 1.5 * np.arange(6), atol=1e-12)
    np.testing.assert_allclose([e.after["z_dot"] for e in res.events], [-1, 1] * 3, rtol=1e-14)
    assert res["z"].min() >= -0.5 - 1e-12 and res["z"].max() <= 1 + 1e-12
    ss, M, F = walls(0.5)
    res = ss.simulate(9.5, x0={"z": 0.0, "z_dot": 1.0}, inputs={F: 0.0}, params={M: 2.0},
                      method=method, **TIGHT)
    np.testing.assert_allclose([e.t for e in res.events], [1.0, 4.0], atol=1e-12)
    np.testing.assert_allclose([e.after["z_dot"] for e in res.events], [-0.5, 0.25],
                               rtol=1e-13)


@pytest.mark.parametrize("z0, v0, push, z1, force", [
    (-0.5, 0.0, -1.0, -0.5, 1.0),  # pressed onto the lower stop: rests, the stop pushes +1
    (-0.5, 0.0, 1.0, 0.0, 0.0),    # pulled off it: free, z = -0.5 + t^2/2
    (1.0, 0.0, 1.0, 1.0, -1.0),    # pressed onto the upper stop
    (-0.5, 1.0, 0.0, 0.5, 0.0),    # leaving the stop
])
def test_start_exactly_on_a_stop(z0, v0, push, z1, force):
    # a run started on a stop: resting there while pressed (the stop force balances the
    # push), free when pulled away or moving away (m = 1)
    ss, M, F = walls(0.5)
    res = ss.simulate(1.0, x0={"z": z0, "z_dot": v0}, inputs={F: push}, params={M: 1.0},
                      **TIGHT)
    assert res["z"][-1] == pytest.approx(z1, abs=1e-12)
    assert res["st.force"][-1] == pytest.approx(force, abs=1e-14)


def test_start_on_a_stop_moving_into_it_bounces():
    # z = -0.5 on the lower stop, z' = -1 into it, e = 0.5: bounces at t = 0 with z' = 0.5
    ss, M, F = walls(0.5)
    res = ss.simulate(1.0, x0={"z": -0.5, "z_dot": -1.0}, inputs={F: 0.0}, params={M: 1.0},
                      **TIGHT)
    assert res["z"][-1] == pytest.approx(0.0, abs=1e-12)


def test_initial_state_outside_a_stop_is_an_error_naming_the_stop():
    ss, M, F = walls(0.5)
    with pytest.raises((ds.SimulationError, ds.ModelError)) as info:
        ss.simulate(1.0, x0={"z": -0.6, "z_dot": 0.0}, inputs={F: 0.0}, params={M: 1.0})
    assert "st" in str(info.value).replace("stop", "") and "lower" in str(info.value)


def test_two_balls_hitting_their_floors_at_once():
    # two identical balls dropped together: each bounces and rests as one ball would
    M, g = ds.parameters("M g")
    net = ds.Network("2balls").add(
        ds.Mass(M, "z1", gravity=g, name="b1"), ds.Stop("z1", upper=0, restitution=0.8,
                                                        name="f1"),
        ds.Mass(M, "z2", gravity=g, name="b2"), ds.Stop("z2", upper=0, restitution=0.8,
                                                        name="f2"))
    ss = net.state_space(outputs=["f1.force", "f2.force"])
    res = ss.simulate(5.0, x0={"z1": -1.0, "z2": -1.0, "z1_dot": 0.0, "z2_dot": 0.0},
                      params={M: 1.0, g: 9.81}, **TIGHT)
    bb = H.BouncingBall(1.0, 0.8, 9.81)
    assert res["f1.force"][-1] == pytest.approx(-9.81) and res["f2.force"][-1] == \
        pytest.approx(-9.81)
    assert _times(res, "rest") == pytest.approx([bb.t_rest] * 2, abs=1e-9)


def test_restitution_as_a_parameter():
    M, g, eps = ds.parameters("M g epsilon")
    net = ds.Network("ball").add(ds.Mass(M, "z", gravity=g),
                                 ds.Stop("z", upper=0, restitution=eps, name="floor"))
    res = net.state_space().simulate(5.0, x0={"z": -1.0, "z_dot": 0.0},
                                     params={M: 1.0, g: 9.81, eps: 0.8}, **TIGHT)
    assert res.events[-1].t == pytest.approx(H.BouncingBall(1.0, 0.8, 9.81).t_rest, abs=1e-9)


def test_stop_on_a_node_reached_through_a_lever():
    # mass at a, lever arms 1 : 2, stop at b <= 0.2 (x_a <= 0.1): under F = 1 (m = 1) a hits
    # at t1 = sqrt(0.2) with speed t1; Newton's law on the gap rate at b reverses x_a' by
    # e = 0.5; the bounces accumulate at t1 (1 + e)/(1 - e) and it rests with the stop
    # taking F d1/d2 = 0.5 at b
    Mp = ds.parameters("M_l")
    F = ds.inputs("F")
    net = ds.Network("lever").add(ds.Mass(Mp, "a"), ds.Force(F, "a"), ds.Lever(1, 2, "a", "b"),
                                  ds.Stop("b", upper=sp.Rational(1, 5), restitution=0.5,
                                          name="st"))
    ss = net.state_space(outputs=["st.force", "b"])
    res = ss.simulate(3.0, x0={"a": 0.0, "a_dot": 0.0}, inputs={F: 1.0}, params={Mp: 1.0},
                      **TIGHT)
    t1 = math.sqrt(0.2)
    ball = H.BouncingBall(0.1, 0.5, 1.0)  # the same flights: height 0.1, "gravity" F/m = 1
    assert ball.t1 == pytest.approx(t1)
    impacts = _times(res, "impact")
    np.testing.assert_allclose(impacts, ball.impact_times(len(impacts)), atol=1e-9)
    assert res.events[0].after["a_dot"] == pytest.approx(-0.5 * t1, rel=1e-12)
    assert res.events[-1].name == "rest on st (upper)"
    assert res.events[-1].t == pytest.approx(ball.t_rest, abs=1e-8)
    assert res["b"][-1] == pytest.approx(0.2, abs=1e-14)
    assert res["st.force"][-1] == pytest.approx(-0.5, rel=1e-12)


@pytest.mark.parametrize("case", ["level depends on x", "stop through exact lever",
                                  "friction through exact lever"])
def test_contacts_whose_force_direction_or_level_depends_on_the_position(case):
    mq, mu_ = ds.parameters("m_q mu_q")
    F = ds.inputs("F")
    if case == "level depends on x":
        # a normal force growing with x: Fc = mu (1 + x^2), Fs = 2 Fc; from x0 = 2 it swings
        # and sticks at the first turning point with |k x| <= Fs(x) (hand-switched SciPy)
        fr = ds.friction(v, Fc=mu_ * (1 + x**2), Fs=2 * mu_ * (1 + x**2))
        ss = ds.Newton([sp.Eq(mq * x.diff(t, 2), -x - fr)], [x]).equations().state_space()
        MU = 0.05

        def law(mode):
            if mode[0] == "stick":
                return (lambda tt, y: [0.0, 0.0]), [], None
            s = mode[1]

            def jump(i, tt, y):
                if abs(y[0]) <= 2 * MU * (1 + y[0] ** 2):
                    return ("stick",), np.array([y[0], 0.0]), "stick"
                return ("slip", -np.sign(y[0])), np.array([y[0], 0.0]), "reverse"

            return ((lambda tt, y: [y[1], -y[0] - MU * (1 + y[0] ** 2) * s]),
                    [H._ev(lambda tt, y: y[1], -s)], jump)

        ref = H.run_modes(law, ("slip", -1.0), [2.0, 0.0], (0.0, 60.0))
        grid = np.linspace(0, 60, 301)
        res = ss.simulate(60.0, x0={x: 2.0, v: 0.0}, params={mq: 1.0, mu_: MU}, t_eval=grid,
                          **TIGHT)
        np.testing.assert_allclose(res["x"], ref(grid)[0], atol=1e-8)
        return
    # mass at a (x_a = sin theta), lever arms 1 : 2 exact (x_b = 2 sin theta): x_a'' = F/m
    # whatever the angle, so the stop b <= 1 is a floor at x_a = 1/2 for a "ball" in
    # gravity F/m = 1 (rests at 3 s for e = 0.5, the stop taking F d1/d2 = 1/2), and
    # friction at b breaks away when the ramp c t reaches (d2/d1) Fs
    if case == "stop through exact lever":
        part, sig = ds.Stop("b", upper=1, restitution=0.5, name="st"), 1.0
    else:
        part, sig = ds.Friction(0.3, "b", Fs=0.8, name="fr"), ds.signals.ramp(0.5)
    net = ds.Network("lx").add(ds.Mass(mq, "a"), ds.Force(F, "a"),
                               ds.Lever(1, 2, "a", "b", exact=True, name="lv"), part)
    ss = net.state_space(outputs=["a"])
    # the friction case stops at 4.2 s: the lever reaches its singular angle (x_a = sin
    # theta = 1, theta = pi/2) at t = 4.48, where the run rightly fails as a blow-up
    res = ss.simulate(5.0 if case == "stop through exact lever" else 4.2,
                      x0={n: 0.0 for n in ss.state_names}, inputs={F: sig},
                      params={mq: 1.0}, **TIGHT)
    if case == "stop through exact lever":
        assert res.events[-1].name == "rest on st (upper)"
        assert res.events[-1].t == pytest.approx(H.BouncingBall(0.5, 0.5, 1.0).t_rest, abs=1e-8)
    else:
        assert res.events[0].t == pytest.approx(3.2, rel=1e-12)
        np.testing.assert_allclose(res["a"], H.RampBreakaway(1.0, 0.5, 0.6, 1.6).x(res.t),
                                   atol=1e-10)


def test_mass_resting_on_a_stop_with_friction_holds_then_breaks_away():
    # pushed into the upper stop (F = 1 > Fs) it hits plastically at t = sqrt(2/0.8) and
    # rests; the push turning to -0.3 (|F| < Fs) lifts it off the stop but friction holds
    # it there; to -0.8 it breaks away with a = (-0.8 + Fc)/m
    Mf, Fc_, Fs_ = ds.parameters("M_f F_cf F_sf")
    F = ds.inputs("F")
    net = ds.Network("sf").add(ds.Mass(Mf, "z"), ds.Force(F, "z"),
                               ds.Stop("z", upper=1, restitution=0, name="st"),
                               ds.Friction(Fc_, "z", Fs=Fs_, name="fr"))
    ss = net.state_space(outputs=["st.force", "fr.force", "fr.stuck"])
    p = {Mf: 1.0, Fc_: 0.2, Fs_: 0.5}
    for after, z_end, stop_force, stuck in [(-0.3, 1.0, 0.0, 1.0), (-0.8, 0.7, 0.0, 0.0)]:
        sig = ds.signals.constant(1.0) + ds.signals.step(after - 1.0, at=2.0)
        res = ss.simulate(3.0, x0={"z": 0.0, "z_dot": 0.0}, inputs={F: sig}, params=p, **TIGHT)
        assert res.events[0].name == "impact st (upper)"
        assert res.events[0].t == pytest.approx(math.sqrt(2 / 0.8), abs=1e-10)
        assert res["z"][-1] == pytest.approx(z_end, abs=1e-12)
        assert res["st.force"][-1] == pytest.approx(stop_force, abs=1e-14)
        assert res["fr.stuck"][-1] == stuck
        assert res["fr.force"][-1] == pytest.approx(-0.3 if stuck else -0.2, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# h. friction parts in a Network, several contacts, batches
# ---------------------------------------------------------------------------------------------

def test_network_friction_on_a_belt_driven_by_a_velocity_source():
    # ds.Friction between the mass and a belt node driven by ds.Velocity: the stick-slip
    # cycle of the closed form; while stuck the force output is what holds the spring, -k x,
    # and in slip it is Fc sign(v_rel) = -Fc
    vb = ds.inputs("v_belt")
    net = ds.Network("belt").add(ds.Mass(m, "x"), ds.Spring(k, "x"), ds.Velocity(vb, "belt"),
                                 ds.Friction(Fc, "x", "belt", Fs=Fs, name="fr"))
    ss = net.state_space(outputs=["fr.force", "fr.stuck", "fr.power"])
    M_, K_, FC, FS, VB = 1.0, 1.0, 0.5, 1.0, 0.2
    cf = H.BeltLimitCycle(M_, K_, FC, FS, VB)
    grid = np.linspace(0, 40, 2001)
    res = ss.simulate(40.0, x0={"x": 0.0, "x_dot": VB}, inputs={vb: VB}, t_eval=grid,
                      params={m: M_, k: K_, Fc: FC, Fs: FS}, **TIGHT)
    np.testing.assert_allclose(res["x"], cf.x(grid), atol=2e-9)
    stuck = res["fr.stuck"] == 1.0
    np.testing.assert_array_equal(stuck[np.abs(cf.v(grid) - VB) > 1e-6], False)
    np.testing.assert_allclose(res["fr.force"][stuck], -K_ * res["x"][stuck], atol=1e-12)
    np.testing.assert_allclose(res["fr.force"][~stuck], -FC, rtol=1e-14)
    # dissipated power F v_rel >= 0 and 0 while stuck
    assert np.all(res["fr.power"] >= 0) and np.all(res["fr.power"][stuck] == 0)


def test_rotational_friction_through_a_gear_breaks_away_at_Ts_over_N():
    # motor J1 on shaft a, gear theta_a = N theta_b, load J2 on b with bearing friction
    # (Tc, Ts): under the motor torque c t the load sees N c t and inertia J2 + N^2 J1, so
    # it breaks away at t = Ts/(N c), and the bearing torque while stuck is N c t
    J1, J2, Tc, Ts = ds.parameters("J1 J2 T_c T_s")
    T = ds.inputs("T")
    N = 3
    net = ds.Network("geared").add(ds.Inertia(J1, "a"), ds.Gear(N, "a", "b"),
                                   ds.Inertia(J2, "b"), ds.Torque(T, "a"),
                                   ds.RotationalFriction(Tc, "b", Ts=Ts, name="brg"))
    ss = net.state_space(outputs=["brg.torque", "brg.stuck", "b"])
    C = 0.1
    cf = H.RampBreakaway(1.5 + N**2 * 0.2, N * C, 0.4, 0.9)
    res = ss.simulate(6.0, x0={n: 0.0 for n in ss.state_names}, inputs={T: ds.signals.ramp(C)},
                      params={J1: 0.2, J2: 1.5, Tc: 0.4, Ts: 0.9}, **TIGHT)
    assert len(res.events) == 1 and res.events[0].name.startswith("leave")
    assert res.events[0].t == pytest.approx(0.9 / (N * C), rel=1e-14)
    np.testing.assert_allclose(res["b"], cf.x(res.t), atol=1e-12)
    pre = res.t < cf.t_break
    np.testing.assert_allclose(res["brg.torque"][pre], N * C * res.t[pre], atol=1e-14)
    assert np.all(res["brg.stuck"][pre] == 1.0)


def test_friction_in_a_lagrangian_through_a_gear_ratio():
    # Lagrangian J theta'^2/2 with the friction of a contact moving at N theta' (a gear or
    # lever to the rubbing surface): generalized force c t - N F(N theta'), break-away when
    # c t = N Ts
    J, Nn, Tc, Ts = ds.parameters("J N T_c T_s")
    th = ds.coordinates("theta")
    w = th.diff(t)
    fr = ds.friction(Nn * w, Fc=Tc, Fs=Ts)
    ss = ds.Lagrangian(J * w**2 / 2, 0, forces={th: c * t - Nn * fr}).equations().state_space(
        outputs={"fr": fr})
    cf = H.RampBreakaway(2.0, 0.4, 3 * 0.2, 3 * 0.5)
    res = ss.simulate(8.0, x0={th: 0.0, w: 0.0}, params={J: 2.0, Nn: 3.0, Tc: 0.2, Ts: 0.5,
                                                          c: 0.4}, **TIGHT)
    assert res.events[0].t == pytest.approx(cf.t_break, rel=1e-14)
    np.testing.assert_allclose(res["theta"], cf.x(res.t), atol=1e-12)


def test_pendulum_with_pivot_friction_sticks_at_the_first_turning_point_it_can_hold():
    # m l^2 theta'' = -m g l sin(theta) - T(theta'): it swings with shrinking amplitude and
    # sticks at the first turning point where |m g l sin(theta)| <= Ts (hand-switched SciPy)
    mp, g, lp, Tc, Ts = ds.parameters("m_p g l T_c T_s")
    th = ds.coordinates("theta")
    w = th.diff(t)
    ss = ds.Lagrangian(mp * lp**2 * w**2 / 2, -mp * g * lp * sp.cos(th),
                       forces={th: -ds.friction(w, Fc=Tc, Fs=Ts)}).equations().state_space()
    MG, TC, TS = 9.81, 0.3, 0.8

    def law(mode):
        if mode[0] == "stick":
            return (lambda tt, y: [0.0, 0.0]), [], None
        s = mode[1]

        def jump(i, tt, y):
            if abs(MG * np.sin(y[0])) <= TS:
                return ("stick",), np.array([y[0], 0.0]), "stick"
            return ("slip", -np.sign(np.sin(y[0]))), np.array([y[0], 0.0]), "reverse"

        return ((lambda tt, y: [y[1], -MG * np.sin(y[0]) - TC * s]),
                [H._ev(lambda tt, y: y[1], -s)], jump)

    ref = H.run_modes(law, ("slip", -1.0), [1.0, 0.0], (0.0, 30.0))
    grid = np.linspace(0, 30, 301)
    kw = dict(x0={th: 1.0, w: 0.0}, params={mp: 1.0, g: 9.81, lp: 1.0, Tc: TC, Ts: TS}, **TIGHT)
    res = ss.simulate(30.0, **kw)
    assert [e.name for e in res.events] == ["slide on theta_dot = 0"]
    assert res.events[0].t == pytest.approx(ref.times("stick")[0], abs=1e-8)
    assert len(res.switches) == len(ref.times("reverse"))
    np.testing.assert_allclose(ss.simulate(30.0, t_eval=grid, **kw)["theta"], ref(grid)[0],
                               atol=1e-8)


def _two_mass_reference(M_, K_, FC, FS, C, t_end):
    """Hand-switched SciPy run of two masses on the ground, each with its own friction
    contact (Fc_i, Fs_i), joined by a spring K; m1 pushed by C sin(t). Each contact is
    stuck (v_i = 0, holding the other forces P_i on its mass, which depend on positions
    and t only) or slipping (m_i v_i' = P_i - Fc_i s_i); a stick ends when |P_i| > Fs_i, a
    slip when v_i crosses 0 (then stick if |P_i| <= Fs_i, else reverse)."""

    def P(tt, y):
        s = K_ * (y[0] - y[1])
        return (C * np.sin(tt) - s, s)

    def law(mode):
        evs, what = [], []
        for i in range(2):
            if mode[i] == 0:
                evs.append(H._ev(lambda tt, y, i=i: P(tt, y)[i] - FS[i], 1.0))
                evs.append(H._ev(lambda tt, y, i=i: P(tt, y)[i] + FS[i], -1.0))
                what += [(i, "break")] * 2
            else:
                evs.append(H._ev(lambda tt, y, i=i: y[2 + i], -mode[i]))
                what.append((i, "rest"))

        def rhs(tt, y):
            p = P(tt, y)
            acc = [0.0 if mode[i] == 0 else (p[i] - FC[i] * mode[i]) / M_[i] for i in range(2)]
            return [y[2] if mode[0] else 0.0, y[3] if mode[1] else 0.0, *acc]

        def jump(j, tt, y):
            i, kind = what[j]
            p = P(tt, y)[i]
            new = list(mode)
            new[i] = 0 if (kind == "rest" and abs(p) <= FS[i]) else (1 if p > 0 else -1)
            y = y.copy()
            y[2 + i] = 0.0
            return tuple(new), y, f"{i}:{'stick' if new[i] == 0 else kind}"

        return rhs, evs, jump

    return H.run_modes(law, (0, 0), [0.0, 0.0, 0.0, 0.0], (0.0, t_end))


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_two_friction_contacts_each_keep_their_own_mode(method):
    # two masses joined by a spring, each on its own friction contact, the first pushed by a
    # sine: they stick and slip at different times; each contact's stick and break-away
    # times are the hand-switched reference's
    m1, m2, kk, Fc1, Fs1, Fc2, Fs2 = ds.parameters("m1 m2 kk F_c1 F_s1 F_c2 F_s2")
    F = ds.inputs("F")
    net = ds.Network("chain").add(
        ds.Mass(m1, "x1"), ds.Mass(m2, "x2"), ds.Spring(kk, "x1", "x2"), ds.Force(F, "x1"),
        ds.Friction(Fc1, "x1", Fs=Fs1, name="f1"), ds.Friction(Fc2, "x2", Fs=Fs2, name="f2"))
    ss = net.state_space(outputs=["f1.stuck", "f2.stuck"])
    M_, K_, FC, FS, C = (1.0, 0.5), 2.0, (0.3, 0.2), (0.6, 0.5), 1.2
    ref = _two_mass_reference(M_, K_, FC, FS, C, 20.0)
    kw = dict(x0={n: 0.0 for n in ss.state_names}, inputs={F: ds.signals.sine(C, 1 / (2 * np.pi))},
              params={m1: M_[0], m2: M_[1], kk: K_, Fc1: FC[0], Fs1: FS[0], Fc2: FC[1],
                      Fs2: FS[1]}, method=method, **TIGHT)
    res = ss.simulate(20.0, **kw)
    for i, name in [(0, "x1_dot"), (1, "x2_dot")]:
        sticks = [lg[0] for lg in ref.log if lg[1] == f"{i}:stick"]
        breaks = [lg[0] for lg in ref.log if lg[1] == f"{i}:break"]
        assert len(sticks) >= 4 and len(breaks) >= 5
        np.testing.assert_allclose(_times(res, f"slide on {name}"), sticks, atol=1e-8)
        np.testing.assert_allclose(_times(res, f"leave {name}"), breaks, atol=1e-8)
    grid = np.linspace(0, 20, 801)
    dense = ss.simulate(20.0, t_eval=grid, **kw)
    np.testing.assert_allclose(dense["x1"], ref(grid)[0], atol=1e-9)
    np.testing.assert_allclose(dense["x2"], ref(grid)[1], atol=1e-9)
    # the two contacts are stuck at different times (their own modes)
    assert np.any(dense["f1.stuck"] != dense["f2.stuck"])


def test_two_friction_parts_on_one_mass_add_their_static_levels():
    # two contacts on the same sliding surface: stuck while the push c t <= Fs1 + Fs2, the
    # holding force shared between them; then Fc1 + Fc2 acts
    Mt, Fc1, Fs1, Fc2, Fs2 = ds.parameters("M_t F_c1 F_s1 F_c2 F_s2")
    F = ds.inputs("F")
    net = ds.Network("two").add(ds.Mass(Mt, "z"), ds.Force(F, "z"),
                                ds.Friction(Fc1, "z", Fs=Fs1, name="f1"),
                                ds.Friction(Fc2, "z", Fs=Fs2, name="f2"))
    ss = net.state_space(outputs=["f1.force", "f2.force"])
    cf = H.RampBreakaway(1.0, 0.5, 0.3, 0.9)
    res = ss.simulate(4.0, x0={"z": 0.0, "z_dot": 0.0}, inputs={F: ds.signals.ramp(0.5)},
                      params={Mt: 1.0, Fc1: 0.1, Fs1: 0.4, Fc2: 0.2, Fs2: 0.5}, **TIGHT)
    assert res.events[0].t == pytest.approx(cf.t_break, rel=1e-14)
    np.testing.assert_allclose(res["z"], cf.x(res.t), atol=1e-12)
    pre = res.t < cf.t_break
    np.testing.assert_allclose(res["f1.force"][pre] + res["f2.force"][pre], 0.5 * res.t[pre],
                               atol=1e-15)
    assert np.all(np.abs(res["f1.force"][pre]) <= 0.4 + 1e-15)
    assert np.all(np.abs(res["f2.force"][pre]) <= 0.5 + 1e-15)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_friction_between_two_bodies_holds_them_together_until_the_shared_force_exceeds_Fs(
        method):
    # m1 pushed by c t carries m2 on it through friction: stuck, both accelerate at
    # c t/(m1 + m2) and friction must give m2 its share, m2 c t/(m1 + m2), which reaches Fs
    # at t_b = Fs (m1 + m2)/(m2 c); then m1 x1'' = c t - Fc, m2 x2'' = Fc (the holding force
    # depends on the accelerations: the stick couples the two mass-matrix rows)
    m1, m2 = ds.parameters("m_1 m_2")
    F = ds.inputs("F")
    net = ds.Network("stack").add(ds.Mass(m1, "x1"), ds.Mass(m2, "x2"), ds.Force(F, "x1"),
                                  ds.Friction(Fc, "x1", "x2", Fs=Fs, name="fr"))
    ss = net.state_space(outputs=["fr.force", "fr.stuck"])
    M1, M2, FC, FS, C = 2.0, 1.0, 0.2, 0.5, 0.3
    tb = FS * (M1 + M2) / (M2 * C)
    res = ss.simulate(8.0, x0={n: 0.0 for n in ss.state_names}, inputs={F: ds.signals.ramp(C)},
                      params={m1: M1, m2: M2, Fc: FC, Fs: FS}, method=method, **TIGHT)
    assert [e.name for e in res.events] == ["leave x1_dot - x2_dot = 0"]
    assert res.events[0].t == pytest.approx(tb, rel=1e-14)
    tt = res.t
    d = np.maximum(tt - tb, 0.0)
    xs0, vs0 = C * tb**3 / (6 * (M1 + M2)), C * tb**2 / (2 * (M1 + M2))
    x1 = np.where(tt < tb, C * tt**3 / (6 * (M1 + M2)),
                  xs0 + vs0 * d + (C * (tb * d**2 / 2 + d**3 / 6) - FC * d**2 / 2) / M1)
    x2 = np.where(tt < tb, C * tt**3 / (6 * (M1 + M2)), xs0 + vs0 * d + FC * d**2 / (2 * M2))
    np.testing.assert_allclose(res["x1"], x1, atol=1e-12)
    np.testing.assert_allclose(res["x2"], x2, atol=1e-12)
    pre = tt < tb
    np.testing.assert_allclose(res["fr.force"][pre], M2 * C * tt[pre] / (M1 + M2), atol=1e-15)
    assert np.all(res["fr.stuck"][pre] == 1.0)


def test_simulate_batch_with_friction_gives_each_member_its_own_stick_point():
    # static levels 0.06 ... 0.55 (none on a turning point): each member sticks at its own
    # first turning point inside |x| <= Fs/k, with .stuck and .force per member
    FSs = np.array([0.06, 0.12, 0.33, 0.55])
    grid = np.linspace(0, 40, 801)
    res = coulomb_spring_mass().simulate_batch(
        40.0, x0={x: 1.0, v: 0.0}, params={m: 1.0, k: 1.0, Fc: 0.05, Fs: FSs}, t_eval=grid,
        **TIGHT)
    assert list(res.status) == ["ok"] * 4
    for i, fs in enumerate(FSs):
        cf = H.CoulombOscillator(1.0, 1.0, 0.05, fs, 1.0)
        np.testing.assert_allclose(res["x"][i], cf.x(grid), atol=1e-8)
        after = grid > cf.t_stick + 1e-6
        assert np.all(res["stuck"][i][after] == 1.0) and np.all(res["stuck"][i][~after] == 0)
        np.testing.assert_allclose(res["fr"][i][after], -cf.x_stick, atol=1e-8)


def test_simulate_batch_of_belts_matches_single_runs():
    # a batch over the belt speed agrees with one simulate() per member
    ss, vb = belt_oscillator()
    grid = np.linspace(0, 30, 301)
    P = {m: 1.0, k: 1.0, Fc: 0.5, Fs: 1.0, b: 0.0}
    FSs = np.array([0.8, 1.0, 1.2])
    res = ss.simulate_batch(30.0, x0={x: 0.0, v: 0.2}, inputs={vb: 0.2},
                            params={**P, Fs: FSs}, t_eval=grid, **TIGHT)
    for i, fs in enumerate(FSs):
        cf = H.BeltLimitCycle(1.0, 1.0, 0.5, fs, 0.2)
        np.testing.assert_allclose(res["x"][i], cf.x(grid), atol=2e-9)


# ---------------------------------------------------------------------------------------------
# i. the review's earlier wrong cases (../shared/reviews/seeds/REPORT.md)
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("law", ["sign", "Piecewise"])
@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_row18_coulomb_block_stops_at_t2_and_stays(method, law):
    # m x'' = -Fc sign(x'), v0 = 1, m = 1, Fc = 0.5: it stops at t = m v0/Fc = 2 after
    # m v0^2/(2 Fc) = 1 m and stays (the review: it accelerated again to v(6) = 2), with
    # the sign written as sign or as a Piecewise (probe_coulomb2)
    Fk = ds.parameters("k_Fc")
    sgn = {"sign": sp.sign(v), "Piecewise": sp.Piecewise((1, v > 0), (-1, v < 0), (0, True))}[law]
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -Fk * sgn)], [x]).equations().state_space()
    grid = np.linspace(0, 6, 61)
    res = ss.simulate(6.0, x0={x: 0.0, v: 1.0}, params={m: 1.0, Fk: 0.5}, t_eval=grid,
                      method=method, **TIGHT)
    np.testing.assert_allclose(res["x"], np.where(grid < 2, grid - grid**2 / 4, 1.0), atol=1e-12)
    np.testing.assert_allclose(res["x_dot"], np.maximum(1 - grid / 2, 0.0), atol=1e-12)


def test_row18_spring_mass_sticks_at_minus_0_05():
    # K = m = 1, Fc = 0.1, x0 = 1.05: turning points 1.05, -0.85, 0.65, -0.45, 0.25, -0.05,
    # and it sticks at -0.05 (|K x| < Fc) from t = 5 pi on (review: it went on to -0.15)
    Fk = ds.parameters("k_Fc")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - Fk * sp.sign(v))],
                   [x]).equations().state_space()
    res = ss.simulate(30.0, x0={x: 1.05, v: 0.0}, params={m: 1.0, k: 1.0, Fk: 0.1}, **TIGHT)
    np.testing.assert_allclose([s.before["x"] for s in res.switches],
                               [-0.85, 0.65, -0.45, 0.25], atol=1e-8)
    assert res.events[0].t == pytest.approx(5 * math.pi, abs=1e-8)
    assert res["x"][-1] == pytest.approx(-0.05, abs=1e-8) and abs(res["x_dot"][-1]) < 1e-15


def test_row18_rotational_coulomb_torque_stops_the_rotor():
    # a netlist Torque(-k sign(w)) on an inertia spun at 1 rad/s stops at t = 2, w(4) = 0
    J, Tk = ds.parameters("J k_Tc")
    net = ds.Network("rot").add(ds.Inertia(J, "w"))
    net.add(ds.Torque(-Tk * sp.sign(net.velocity("w")), "w", name="Tc"))
    res = net.state_space().simulate(4.0, x0={"w": 0, "w_dot": 1.0}, params={J: 1.0, Tk: 0.5},
                                     **TIGHT)
    assert abs(res["w_dot"][-1]) < 1e-15 and res["w"][-1] == pytest.approx(1.0, abs=1e-12)


def test_row20_stiction_holds_a_push_below_the_static_level():
    # F_a = 0.3 < F_st = 0.5 from rest: the block stays (the review: x(2) = -0.4, backwards)
    Fst = ds.parameters("F_st")
    Fa = ds.inputs("F_a")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), Fa - Fst * sp.sign(v))], [x]).equations() \
        .state_space()
    res = ss.simulate(2.0, x0={x: 0.0, v: 0.0}, inputs={Fa: 0.3}, params={m: 1.0, Fst: 0.5},
                      **TIGHT)
    assert res["x"][-1] == 0.0 and res.t[-1] == 2.0


def test_row20_belt_carries_the_stuck_mass_to_Fst_over_K():
    # belt at 0.1 m/s, K = 1, F = F_st sign(v - vb) = 0.5: the mass rides with the belt and
    # reaches x = F_st/K = 0.5 at t = 5 (the review: x(5) = -0.096)
    Fst = ds.parameters("F_st")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - Fst * sp.sign(v - 0.1))],
                   [x]).equations().state_space()
    res = ss.simulate(5.0, x0={x: 0.0, v: 0.1}, params={m: 1.0, k: 1.0, Fst: 0.5}, **TIGHT)
    assert res["x"][-1] == pytest.approx(0.5, abs=1e-12)


@pytest.mark.slow
def test_row64_saturation_settles_at_its_limit():
    # x' = -x + sat(u), u = 3 from t = 1: x = 1 - e^-(t - 1) -> x(20) = 1 - e^-19
    u = ds.inputs("u")
    ss = ds.StateSpace([-xs + ds.saturation(u, -1, 1)], [xs], inputs=[u])
    res = ss.simulate(20.0, x0={xs: 0}, inputs={u: ds.signals.step(3.0, at=1.0)}, **TIGHT)
    assert res["x"][-1] == pytest.approx(1 - math.exp(-19), abs=1e-9)
    # saturation in a feedback loop: x' = -sat(10 (x - 0.3)): rate 1 until x = 0.2 at
    # t = 0.7, then exponential with rate 10
    ss = ds.StateSpace([-ds.saturation(10 * (xs - 0.3), -1, 1)], [xs])
    grid = np.linspace(0, 3, 301)
    res = ss.simulate(3.0, x0={xs: -0.5}, t_eval=grid, **TIGHT)
    expect = np.where(grid < 0.7, -0.5 + grid, 0.3 - 0.1 * np.exp(-10 * (grid - 0.7)))
    np.testing.assert_allclose(res["x"], expect, atol=1e-9)


def test_row65_dead_zone():
    # x' = -x + dz(u), zone [-0.5, 0.5]: u = 2 -> 1.5 (1 - e^-t), u = 0.3 -> exactly 0
    u = ds.inputs("u")
    ss = ds.StateSpace([-xs + ds.dead_zone(u, -0.5, 0.5)], [xs], inputs=[u])
    assert ss.simulate(30.0, x0={xs: 0}, inputs={u: 2.0}, **TIGHT)["x"][-1] == \
        pytest.approx(1.5 * (1 - math.exp(-30)), abs=1e-9)
    assert ss.simulate(30.0, x0={xs: 0}, inputs={u: 0.3}, **TIGHT)["x"][-1] == 0.0


def test_row66_piecewise_play_operator_follows_the_closed_form():
    # y' = u' while pushed at an edge of the gap (|u - y| = b, u moving outward), else 0;
    # on u = sin t, b = 0.2: the play operator, y(pi/2) = 0.8, y(3 pi/2) = -0.8 (it rests
    # on an edge while pushed; the turning surface cos t = 0 releases it: the held surface
    # is decided again at that crossing)
    y = sp.Symbol("y", real=True)
    bb = 0.2
    up, uu = sp.cos(t), sp.sin(t)
    ss = ds.StateSpace([sp.Piecewise((up, (uu - y >= bb) & (up > 0)),
                                     (up, (y - uu >= bb) & (up < 0)), (0, True))], [y])
    grid = np.linspace(0, 4 * np.pi, 801)
    res = ss.simulate(4 * np.pi, x0={y: 0.0}, t_eval=grid, **TIGHT)
    np.testing.assert_allclose(res["y"], H.play_sine(grid, 1.0, 1.0, 2 * bb), atol=1e-8)


def test_row67_relay_feedback_slides_at_one_and_the_relay_oscillator_period():
    # x' = -x + 2 sign(1 - x): reaches 1 at ln 2 and slides there (the review: -1.96);
    # q'' = -sign(q) from q = 1: period 4 sqrt(2), amplitude kept
    ss = ds.StateSpace([-xs + 2 * sp.sign(1 - xs)], [xs])
    res = ss.simulate(5.0, x0={xs: 0}, **TIGHT)
    assert res["x"][-1] == pytest.approx(1.0, abs=1e-12)
    assert res.events[0].t == pytest.approx(math.log(2), abs=1e-9)
    q = ds.coordinates("q")
    rel = ds.Newton([sp.Eq(q.diff(t, 2), -sp.sign(q))], [q]).equations().state_space()
    grid = np.linspace(0, 30, 3001)
    rr = rel.simulate(30.0, x0={q: 1.0, q.diff(t): 0}, t_eval=grid, **TIGHT)
    crossings = np.array([s.t for s in rel.simulate(30.0, x0={q: 1.0, q.diff(t): 0},
                                                    **TIGHT).switches])
    np.testing.assert_allclose(np.diff(crossings), 2 * math.sqrt(2), atol=1e-9)
    assert rr["q"].max() == pytest.approx(1.0, abs=1e-9)
    assert rr["q"].min() == pytest.approx(-1.0, abs=1e-6)


def test_row68_relay_with_hysteresis_drives_a_lag_with_period_2_ln3():
    # x' = -x + r, r = -1 once x rises to 0.5, +1 once it falls to -0.5: period
    # 2 ln((1 + h)/(1 - h)) = 2 ln 3 for h = 0.5, x between -0.5 and 0.5
    u = ds.relay(xs, on=0.5, off=-0.5, high=-1, low=1)
    ss = ds.StateSpace([-xs + u], [xs], outputs={"u": u})
    res = ss.simulate(20.0, x0={xs: 0.0}, **TIGHT)
    sw = np.array([s.t for s in res.switches])
    np.testing.assert_allclose(sw[2:] - sw[:-2], 2 * math.log(3), atol=1e-9)
    assert sw[0] == pytest.approx(math.log(2), abs=1e-9)  # 1 - e^-t = 0.5
    assert res["x"].max() <= 0.5 + 1e-12 and res["x"].min() >= -0.5 - 1e-12


def test_a_state_held_on_one_surface_leaves_it_when_another_surface_changes_its_law():
    # x' = -1 until x = 0, where it rests (x' = 0 at and below 0); at t = 1 the surface
    # y = 1 (y = t) switches x' to 1 on both sides: x(2) = 1 exactly, not 0
    x, y = sp.symbols("x y", real=True)
    f = sp.Piecewise((1, y > 1), (sp.Piecewise((-1, x > 0), (0, True)), True))
    ss = ds.StateSpace([f, sp.Integer(1)], [x, y], [])
    res = ss.simulate(2.0, x0={x: 0.5, y: 0.0}, rtol=1e-10, atol=1e-12)
    assert res.status == "ok"
    assert res["x"][-1] == pytest.approx(1.0, abs=1e-9)
    # it rests on x = 0 from t = 0.5 to the switch at t = 1. The run takes that rest in one
    # step (x' = 0 and y' = 1 exactly), so its step ends there are only the rest's two ends,
    # each found to within rounding on either side of 0.5 and 1 (a window strictly inside
    # them held only a rounding-early switch point): read the rest between
    # them from the dense output, and its ends from the records
    assert [e.t for e in res.events] == [pytest.approx(0.5, abs=1e-9)]
    assert [s.t for s in res.switches] == [pytest.approx(1.0, abs=1e-9)]
    rest = np.linspace(0.5, 1.0, 51)[1:-1]
    assert np.max(np.abs(res.at(rest)["x"])) <= 1e-12
    ends = (res.t > 0.5 - 1e-9) & (res.t < 1.0 + 1e-9)
    assert ends.sum() >= 2 and np.max(np.abs(res["x"][ends])) <= 1e-12

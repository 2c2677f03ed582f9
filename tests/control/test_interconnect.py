"""Closed loops by signal names (dynsim.control.interconnect) around controllers that are models
(dynsim.control.controllers), checked against python-control on the separately linearized parts,
closed forms and simulation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples

control = pytest.importorskip("control")


def servo(name="plant"):
    """J theta'' + b theta' = tau (dynsim.examples.position_servo)."""
    ex = examples.position_servo(name)
    return ex.ss, ex.values


def pid_tf(kp, ki, kd, Tf):
    """The PID's C(s) = kp + ki/s + kd s/(1 + Tf s) as a python-control TF."""
    s = control.tf("s")
    return kp + ki / s + kd * s / (1 + Tf * s)


def test_feedback_poles_equal_python_controls_feedback_of_the_linearized_parts():
    plant, vals = servo()
    pid = ds.PID(kp=20, ki=5, kd=2, Tf=0.01)
    loop = ds.feedback(plant, pid)
    assert [u.name for u in loop.inputs] == ["r"]
    assert "plant.theta" in loop.output_names and "pid.u" in loop.output_names
    poles = np.sort_complex(loop.linearize(params=vals).eigenvalues())
    P = plant.linearize(params=vals).to_control()[0, 0]
    ref = np.sort_complex(control.feedback(P * pid_tf(20, 5, 2, 0.01), 1).poles())
    np.testing.assert_allclose(poles, ref, rtol=1e-9)


def test_explicit_connections_are_the_same_loop_as_feedback():
    plant, vals = servo()
    pid = ds.PID(kp=20, ki=5, kd=2, Tf=0.01)
    loop = ds.interconnect([plant, pid],
                           connections=[("plant.tau", "pid.u"), ("pid.e", "-plant.theta")],
                           inputs={"r": "pid.e"}, outputs={"angle": "plant.theta"})
    assert loop.output_names == ["angle"]
    a = np.sort_complex(loop.linearize(params=vals).eigenvalues())
    b = np.sort_complex(ds.feedback(plant, pid).linearize(params=vals).eigenvalues())
    np.testing.assert_allclose(a, b, rtol=1e-12)
    # a unit step of r: the type-1 loop settles at theta = 1
    res = loop.simulate(3.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                        inputs={"r": 1.0}, method="expm", t_eval=[3.0])
    assert res["angle"][-1] == pytest.approx(1.0, abs=2e-3)


def test_a_linear_algebraic_loop_is_solved_exactly():
    """x' = -x + u, y = x + d u (a feedthrough) under u = -k y: u = -k x / (1 + k d), so
    x' = -(1 + k / (1 + k d)) x."""
    x = sp.Symbol("x")
    k, d = ds.parameters("k d", positive=True)
    u = ds.inputs("u")
    plant = ds.StateSpace([-x + u], [x], inputs=[u], outputs={"y": x + d * u}, name="P")
    yin = ds.inputs("y")
    gain = ds.Static({"u": -k * yin}, [yin], name="K")
    loop = ds.interconnect([plant, gain], connections=[("P.u", "K.u"), ("K.y", "P.y")])
    rate = loop.f[0]
    assert sp.simplify(rate + (1 + k / (1 + k * d)) * x) == 0


def test_an_ill_posed_or_nonlinear_algebraic_loop_is_an_error_naming_it():
    x = sp.Symbol("x")
    u = ds.inputs("u")
    plant = ds.StateSpace([-x + u], [x], inputs=[u], outputs={"y": x + u}, name="P")
    yin = ds.inputs("y")
    with pytest.raises(ds.ModelError, match=r"algebraic loop .*P\.u.*ill posed"):
        ds.interconnect([plant, ds.Static({"u": yin}, [yin], name="K")],
                        connections=[("P.u", "K.u"), ("K.y", "P.y")])  # u = x + u
    with pytest.raises(ds.ModelError, match="algebraic loop .*nonlinearly"):
        ds.interconnect([plant, ds.Static({"u": -yin ** 3}, [yin], name="K")],
                        connections=[("P.u", "K.u"), ("K.y", "P.y")])


def test_connection_errors_name_the_signals():
    plant, _ = servo()
    pid = ds.PID(kp=1, ki=1)
    with pytest.raises(ds.ModelError, match="no system is called 'ctrl'"):
        ds.interconnect([plant, pid], connections=[("ctrl.e", "plant.theta")])
    with pytest.raises(ds.ModelError, match="system plant has no output 'omega'"):
        ds.interconnect([plant, pid], connections=[("pid.e", "plant.omega")])
    with pytest.raises(ds.ModelError, match="input pid.e is driven twice"):
        ds.interconnect([plant, pid], connections=[("pid.e", "plant.theta"),
                                                   ("pid.e", "plant.theta_dot"),
                                                   ("plant.tau", "pid.u")])
    with pytest.raises(ds.ModelError, match=r"input\(s\) plant.tau are neither connected"):
        ds.interconnect([plant, pid], connections=[("pid.e", "plant.theta")])
    with pytest.raises(ds.ModelError, match="has no name"):
        ds.interconnect([plant, ds.StateSpace([0], [sp.Symbol("z")])])
    with pytest.raises(ds.ModelError, match="systems a and b share the input symbol tau"):
        ds.interconnect({"a": plant, "b": plant}, connections=[("a.tau", 0), ("b.tau", 0)])


@pytest.mark.slow
def test_clamping_anti_windup_reduces_the_overshoot_of_a_saturated_loop():
    """A large step into a PI loop whose actuator saturates: without anti-windup the
    integrator winds up and the position overshoots far more than with clamping or
    back-calculation (Astrom and Hagglund, ch. 3.5)."""
    plant, vals = servo()
    peaks = {}
    for aw in (None, "clamping", "back-calculation"):
        pid = ds.PID(kp=2.0, ki=4.0, limits=(-0.5, 0.5), anti_windup=aw)
        loop = ds.feedback(plant, pid)
        res = loop.simulate(15.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                            inputs={"r": 5.0}, t_eval=np.linspace(0, 15, 1501))
        assert res.status == "ok"
        assert np.max(np.abs(res["pid.u"])) <= 0.5 + 1e-9  # the limits hold
        peaks[aw] = res.step_info("plant.theta")["Overshoot"]
    assert peaks["clamping"] < 0.5 * peaks[None]
    assert peaks["back-calculation"] < 0.5 * peaks[None]


@pytest.mark.slow
def test_setpoint_weighting_changes_the_step_not_the_poles():
    """b and c weigh r in the P and D terms only: the closed-loop poles are those of the
    unweighted loop, the reference-to-output zeros (and the overshoot) differ."""
    plant, vals = servo()
    wpid = ds.PID(kp=20, ki=5, kd=2, Tf=0.01, b=0.3, c=0.0)
    loop = ds.interconnect([plant, wpid], connections=[("plant.tau", "pid.u"),
                                                       ("pid.y", "plant.theta")],
                           inputs={"r": "pid.r"})
    a = np.sort_complex(loop.linearize(params=vals).eigenvalues())
    b = np.sort_complex(ds.feedback(plant, ds.PID(kp=20, ki=5, kd=2, Tf=0.01))
                        .linearize(params=vals).eigenvalues())
    np.testing.assert_allclose(a, b, rtol=1e-10)
    t = np.linspace(0, 5, 2001)
    weighted = loop.simulate(5.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                             inputs={"r": 1.0}, method="expm", t_eval=t)
    plain_loop = ds.feedback(plant, ds.PID(kp=20, ki=5, kd=2, Tf=0.01))
    plain = plain_loop.simulate(5.0, x0={n: 0.0 for n in plain_loop.state_names},
                                params=vals, inputs={"r": 1.0}, method="expm", t_eval=t)
    assert (weighted.step_info("plant.theta")["Overshoot"]
            < plain.step_info("plant.theta")["Overshoot"])


def test_transfer_function_block_realizes_its_transfer_function_exactly():
    """The controllable canonical form of (2 s + 3)/(s^2 + 4 s + 5), linearized and turned
    back into G(s), is the same rational function; a symbolic one too."""
    blk = ds.TransferFunction([2, 3], [1, 4, 5], name="G")
    G = blk.linearize().tf()
    assert sp.simplify(G.to_expr() - (2 * ds.s + 3) / (ds.s ** 2 + 4 * ds.s + 5)) == 0
    w = ds.parameters("w", positive=True)
    blk = ds.TransferFunction(w ** 2 / (ds.s ** 2 + sp.sqrt(2) * w * ds.s + w ** 2),
                              name="B")
    G = blk.linearize().tf()
    assert sp.simplify(G.to_expr() - w ** 2 / (ds.s ** 2 + sp.sqrt(2) * w * ds.s + w ** 2)) \
        == 0
    with pytest.raises(ds.ModelError, match="improper"):
        ds.TransferFunction([1, 0, 0], [1, 1])


def test_linear_system_block_linearizes_to_its_matrices():
    A = [[0, 1], [-2, -3]]
    blk = ds.LinearSystem(A, [[0], [1]], [[1, 0]], [[0.5]], name="L")
    lin = blk.linearize(u0={"L.u0": 0})
    assert lin.A == sp.Matrix(A) and lin.B == sp.Matrix([[0], [1]])
    assert lin.C == sp.Matrix([[1, 0]]) and lin.D == sp.Matrix([[0.5]])


@pytest.mark.slow
def test_step_info_equals_python_controls_on_a_linear_system():
    """A second-order loop's step response gives python-control's step_info figure for
    figure: ours are read off the dense output (exact), python-control's off its samples,
    so on a fine grid (dt = 2e-5) its times are ours to within a step dt and its levels
    to within the grid's O(dt^2) at the extrema."""
    blk = ds.TransferFunction([9], [1, 1.2, 9], name="G")
    res = blk.simulate(12.0, x0={n: 0.0 for n in blk.state_names}, inputs={"G.u": 1.0},
                       method="expm", t_eval=np.linspace(0, 12, 31))
    ours = res.step_info("y", final=1.0)  # python-control takes the DC gain, here 1
    t = np.linspace(0, 12, 600001)
    ref = control.step_info(control.tf([9], [1, 1.2, 9]), T=t)
    for key, value in ref.items():
        tol = 1.01 * (t[1] - t[0]) if "Time" in key else 1e-7 * max(1.0, abs(value))
        assert ours[key] == pytest.approx(value, abs=tol), key


def test_margins_equal_python_controls_stability_margins():
    plant, vals = servo()
    pid = ds.PID(kp=20, ki=5, kd=2, Tf=0.01)
    open_loop = ds.interconnect([plant, pid], connections=[("plant.tau", "pid.u")],
                                inputs={"e": "pid.e"}, outputs={"theta": "plant.theta"})
    m = open_loop.linearize(params=vals).margins()
    P = plant.linearize(params=vals).to_control()[0, 0]
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(P * pid_tf(20, 5, 2, 0.01))
    assert m["phase_margin"] == pytest.approx(pm, rel=1e-6)
    assert m["gain_crossover"] == pytest.approx(wgc, rel=1e-6)


def test_lqr_state_feedback_gives_python_controls_closed_loop_poles():
    plant, vals = servo()
    lin = plant.linearize(params=vals)
    K = ds.design.lqr(lin, Q={"theta": 100.0, "theta_dot": 1.0}, R=[[0.1]])
    closed = ds.state_feedback(plant, K)
    poles = np.sort_complex(closed.linearize(params=vals).eigenvalues())
    A, B, _, _ = lin.arrays()
    Kn, _, _ = control.lqr(A, B, np.diag([100.0, 1.0]), [[0.1]])
    np.testing.assert_allclose(poles, np.sort_complex(np.linalg.eigvals(A - B @ Kn)),
                               rtol=1e-9)


def test_an_observer_estimates_the_state_with_the_placed_error_dynamics():
    """A Luenberger observer fed the plant's input and measured angle: its estimate
    converges to the true state, the error decaying at the placed poles (-20, -25)."""
    th, w = sp.symbols("th w")
    tau = ds.inputs("tau")
    plant = ds.StateSpace([w, (-0.1 * w + tau) / 0.01], [th, w], outputs={"th": th},
                          name="P")  # the servo, J = 0.01, b = 0.1, measuring the angle
    lin = plant.linearize()
    L = ds.design.observer_gain(lin, [-20.0, -25.0])
    obs = ds.observer(lin, L)
    loop = ds.interconnect([plant, obs], connections=[("obs.th", "P.th")],
                           inputs={"tau": ["P.tau", "obs.tau"]},
                           outputs={"w": "P.w", "w_hat": "obs.w"})
    res = loop.simulate(1.0, x0={"th": 0.1, "w": 2.0, "obs.th_hat": 0.0, "obs.w_hat": 0.0},
                        inputs={"tau": 0.05}, method="expm", t_eval=[0.0, 0.5, 1.0])
    err = np.abs(res["w"] - res["w_hat"])
    # e(t) = c1 e^{-20 t} + c2 e^{-25 t}: from 2 at t = 0 to below 2e-7 at t = 1
    assert err[0] == pytest.approx(2.0) and err[-1] < 100 * np.exp(-20.0)


def test_symbolic_loops_compose_with_sympys_control_blocks_exactly():
    """G(s) = 1/(J s^2 + b s) from lin.tf(), closed with a symbolic proportional gain by
    sympy's Feedback(Series(K, G)), is exactly the transfer function of the loop dynsim
    interconnects and linearizes: K / (J s^2 + b s + K)."""
    from sympy.physics.control import Feedback, Series, TransferFunction

    plant, _ = servo()
    kp = ds.parameters("kp")
    G = plant.linearize().tf(input="tau", output="theta")
    closed = Feedback(Series(TransferFunction(kp, 1, ds.s), G)).doit()
    loop = ds.feedback(plant, ds.PID(kp=kp))
    H = loop.linearize().tf(input="r", output="plant.theta")
    assert sp.simplify(closed.to_expr() - H.to_expr()) == 0
    J, b = sorted(plant.parameters, key=lambda p: p.name)
    assert sp.simplify(H.to_expr() - kp / (J * ds.s**2 + b * ds.s + kp)) == 0


def test_bode_root_locus_and_nyquist_are_python_controls_on_the_named_channel():
    plant, vals = servo()
    lin = plant.linearize(params=vals)
    P = lin.to_control()[0, 0]
    w = np.logspace(-1, 3, 50)
    ours = lin.bode(input="tau", output="theta", omega=w, plot=False)
    ref = control.frequency_response(P, w)
    np.testing.assert_allclose(ours.magnitude, ref.magnitude, rtol=1e-12)
    np.testing.assert_allclose(ours.phase, ref.phase, rtol=1e-12)
    rl = lin.root_locus(input="tau", output="theta", gains=[0.0, 1.0, 10.0], plot=False)
    np.testing.assert_allclose(np.sort_complex(rl.loci[2]),
                               np.sort_complex(control.feedback(P * 10.0, 1).poles()),
                               rtol=1e-9)
    ny = lin.nyquist(input="tau", output="theta", plot=False)  # (its own contour: the
    ref_ny = control.nyquist_response(P)                        # pole at 0 is indented)
    assert ny.count == ref_ny.count
    np.testing.assert_allclose(ny.response, ref_ny.response, rtol=1e-12)
    with pytest.raises(ds.ModelError, match="name the output"):
        lin.bode(plot=False)

"""Closed-loop simulation (issue 11): the servo + PID + saturation loop of
examples/servo_pid.py for 10 s, dynsim's compiled loop against python-control's
``input_output_response`` on the same nonlinear loop written as NonlinearIOSystems with
NumPy right-hand sides, both RK45 at rtol 1e-6; the final states agree."""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

import control
import numpy as np

spec = importlib.util.spec_from_file_location(
    "servo_pid", Path(__file__).resolve().parents[1] / "examples" / "servo_pid.py")
servo_pid = importlib.util.module_from_spec(spec)
spec.loader.exec_module(servo_pid)

R, L, K, J, B = 1.0, 0.5e-3, 0.05, 2e-5, 1e-5
KP, KI, KD, TF, VMAX = 2.0, 2.0, 0.05, 1e-3, 6.0


def python_control_loop():
    """The same loop as python-control NonlinearIOSystems: motor (shaft, speed, current)
    and a PID with its filter and the saturation, clamping anti-windup."""
    def motor(t, x, u, params):
        th, w, i = x
        return [w, (K * i - B * w) / J, (u[0] - R * i - K * w) / L]

    plant = control.nlsys(motor, lambda t, x, u, params: x[0], inputs=["u"], outputs=["y"],
                          states=3, name="servo")

    def pid_v(x, e):
        return KP * e + x[0] + KD * (e - x[1]) / TF

    def pid_upd(t, x, u, params):
        e = u[0] - u[1]
        v = pid_v(x, e)
        rate = KI * e
        if (v > VMAX and KI * e > 0) or (v < -VMAX and KI * e < 0):
            rate = 0.0
        return [rate, (e - x[1]) / TF]

    def pid_out(t, x, u, params):
        return np.clip(pid_v(x, u[0] - u[1]), -VMAX, VMAX)

    pid = control.nlsys(pid_upd, pid_out, inputs=["r", "y"], outputs=["u"], states=2,
                        name="pid")
    return control.interconnect([plant, pid], inplist=["pid.r"], outlist=["servo.y"],
                                connections=[["servo.u", "pid.u"], ["pid.y", "servo.y"]])


def main() -> None:
    os.environ.setdefault("DYNSIM_CACHE", tempfile.mkdtemp(prefix="dynsim-control-"))
    t_end = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    models, vals = servo_pid.loops()
    loop = models["clamping"]
    x0 = {n: 0.0 for n in loop.state_names}
    t0 = time.perf_counter()
    first = loop.simulate(t_end, x0=x0, params=vals, inputs={"r": 10.0}, method="RK45")
    t_first = time.perf_counter() - t0
    res = loop.simulate(t_end, x0=x0, params=vals, inputs={"r": 10.0}, method="RK45")
    ours = res.stats["wall_time"]
    sys_pc = python_control_loop()
    t0 = time.perf_counter()
    out = control.input_output_response(sys_pc, [0, t_end], 10.0, X0=np.zeros(5),
                                        solve_ivp_method="RK45",
                                        solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-9})
    t_pc = time.perf_counter() - t0
    diff = abs(res["servo.shaft"][-1] - out.outputs[-1])
    print(f"servo + PID + saturation, {t_end:g} s, RK45 rtol 1e-6: dynsim "
          f"{ours * 1e3:.2f} ms ({res.stats['steps']} steps; first call with C generation "
          f"and compile {t_first:.2f} s) | python-control input_output_response "
          f"{t_pc * 1e3:.0f} ms | {t_pc / ours:.0f}x (target 100x) | final angle differs "
          f"by {diff:.1e}")
    del first
    # the same loop with the PID sampled at 1 kHz (ZOH, the voltage limited after it)
    servo, vals = servo_pid.plant()
    pid = servo_pid.ds.PID(kp=KP, ki=KI, kd=KD, Tf=TF)
    digital = servo_pid.ds.feedback(
        servo, servo_pid.ds.Discrete(pid, 1e-3, limits=(-VMAX, VMAX)), plant_output="shaft")
    xd = {n: 0.0 for n in digital.state_names}
    digital.simulate(t_end, x0=xd, params=vals, inputs={"r": 10.0}, method="RK45")
    sampled = digital.simulate(t_end, x0=xd, params=vals, inputs={"r": 10.0}, method="RK45")
    t_d = sampled.stats["wall_time"]
    print(f"the same loop, PID sampled at 1 kHz: {t_d * 1e3:.2f} ms "
          f"({sampled.stats['samples']} samples, {sampled.stats['steps']} steps) against "
          f"{ours * 1e3:.2f} ms continuous: {t_d / ours:.2f}x (target < 3x)")


if __name__ == "__main__":
    main()

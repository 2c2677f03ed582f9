"""A DC servomotor's position loop: a PID with a derivative filter and an actuator that
saturates at +-V_max, with and without anti-windup, as a netlist plant closed by signal
names. A large step winds the integrator up while the voltage is saturated; clamping and
back-calculation keep the overshoot near the unsaturated loop's.

Plant: a voltage source u drives a DC machine (R, L, K) whose shaft turns an inertia J
with viscous friction b; the measured output is the shaft angle.
"""

from __future__ import annotations

import numpy as np

import dynsim as ds


def plant():
    R, L, K, J, b = ds.parameters("R L K J b")
    u = ds.inputs("u")
    net = ds.Network("servo").add(
        ds.VoltageSource(u, "a", name="V"),
        ds.DCMachine(R, L, K, K, "a", shaft="shaft", name="motor"),
        ds.Inertia(J, "shaft", name="rotor"),
        ds.RotationalDamper(b, "shaft", name="bearing"),
    )
    ss = net.state_space()
    return ss.named("servo"), {R: 1.0, L: 0.5e-3, K: 0.05, J: 2e-5, b: 1e-5}


def loops(v_max: float = 6.0):
    servo, vals = plant()
    gains = dict(kp=2.0, ki=2.0, kd=0.05, Tf=1e-3)
    out = {}
    for aw in (None, "clamping", "back-calculation"):
        pid = ds.PID(**gains, limits=(-v_max, v_max), anti_windup=aw)
        out[aw] = ds.feedback(servo, pid, plant_output="shaft")
    out["linear"] = ds.feedback(servo, ds.PID(**gains), plant_output="shaft")
    return out, vals


def run(step: float = 10.0, t_end: float = 3.0) -> dict:
    models, vals = loops()
    t = np.linspace(0, t_end, 3001)
    info = {}
    for key, loop in models.items():
        res = loop.simulate(t_end, x0={n: 0.0 for n in loop.state_names}, params=vals,
                            inputs={"r": step}, t_eval=t)
        info[key] = res.step_info("servo.shaft")
        info[key]["max_voltage"] = float(np.max(np.abs(res["pid.u"])))
    return info


if __name__ == "__main__":
    for key, figures in run().items():
        print(f"{key!s:>16}: overshoot {figures['Overshoot']:6.1f} %, settling "
              f"{figures['SettlingTime']:.3f} s, |u| <= {figures['max_voltage']:.2f} V")

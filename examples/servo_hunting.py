"""Hunting: a PID position loop around a servo with dry friction. With Coulomb friction
alone (Fs = Fc) the describing function of the friction predicts no limit cycle, and the
simulated loop has none: the shaft sticks, the integrator winds up, it slips a little and
sticks closer to the setpoint, the error shrinking slip by slip (at 0.003 rad, then 1.5e-4
rad 20 s later); with stiction (Fs > Fc) the loop hunts in a
stick-slip cycle: the integrator winds up while the shaft sticks, the shaft breaks away at
Fs, slides past the setpoint against the lower Fc, sticks again on the other side, and so
on with a fixed period and amplitude (Olsson and Astrom, "Friction generated limit
cycles", IEEE TCST 9, 2001).

What the describing function can and cannot say here: the loop seen by the friction is
G(s) = speed / (-friction torque) with the PID closed, and where G(j omega) is real it is
positive, while every odd friction curve F(v) with F(v) v > 0 (Coulomb, Stribeck, viscous)
has a real positive N(A). So no sinusoidal balance G N = -1 exists for any static friction
law: the describing function rightly predicts no cycle for Coulomb friction, and the
stick-slip cycle comes from the sticking itself (the speed held at 0 for a finite time,
not a sinusoid), which a single-sinusoid describing function does not represent.

Plant: J theta'' + b theta' = tau - F_friction(theta'), J = 0.01, b = 0.01;
PID kp = 2, ki = 10, kd = 0.1 (Tf = 5 ms); Fc = 0.3; a unit step of the setpoint.
"""

from __future__ import annotations

import numpy as np

import dynsim as ds

KP, KI, KD, TF = 2.0, 10.0, 0.1, 5e-3


def loop_with_friction():
    th = ds.coordinates("theta")
    J, b, Fc, Fs = ds.parameters("J b Fc Fs")
    tau = ds.inputs("tau")
    w = th.diff(ds.t)
    L = ds.Lagrangian(J * w**2 / 2, 0, b * w**2 / 2, coordinates=[th],
                      forces={th: tau - ds.friction(w, Fc, Fs)})
    plant = L.equations().state_space().named("plant")
    loop = ds.feedback(plant, ds.PID(kp=KP, ki=KI, kd=KD, Tf=TF))
    return loop, (J, b, Fc, Fs)


def describing_function_prediction(fc: float = 0.3):
    """Harmonic balance of the loop from the friction torque to the speed with Coulomb
    friction's describing function N(A) = 4 Fc / (pi A)."""
    th = ds.coordinates("theta")
    J, b = ds.parameters("J b")
    tau, d = ds.inputs("tau d")
    w = th.diff(ds.t)
    L = ds.Lagrangian(J * w**2 / 2, 0, b * w**2 / 2, coordinates=[th], forces={th: tau + d})
    plant = L.equations().state_space().named("plant")
    loop = ds.feedback(plant, ds.PID(kp=KP, ki=KI, kd=KD, Tf=TF), plant_input="tau")
    lin = loop.linearize(params={J: 0.01, b: 0.01})
    return ds.limit_cycles(lin, "coulomb_friction", input="d", output="plant.theta_dot",
                           Fc=fc)


def hunt(fs: float, fc: float = 0.3, t_end: float = 40.0) -> dict:
    loop, (J, b, Fc, Fs) = loop_with_friction()
    res = loop.simulate(t_end, x0={n: 0.0 for n in loop.state_names},
                        params={J: 0.01, b: 0.01, Fc: fc, Fs: fs}, inputs={"r": 1.0},
                        t_eval=np.linspace(0, t_end, 40001))
    late = res.t > t_end / 2
    e = res["plant.theta"][late] - 1.0
    crossings = res.t[late][np.flatnonzero(np.diff(np.sign(e)) != 0)]
    half = np.diff(crossings)
    return {"status": res.status, "amplitude": float(np.max(np.abs(e))),
            "period": float(2 * np.mean(half)) if half.size else float("nan"),
            "period_spread": float(np.std(half) / np.mean(half)) if half.size else 0.0,
            "crossings": int(crossings.size)}


def run() -> dict:
    return {"prediction": describing_function_prediction(), "coulomb": hunt(0.3),
            "stiction": hunt(1.0), "mild_stiction": hunt(0.45)}


if __name__ == "__main__":
    out = run()
    print("describing function, Coulomb friction:", out["prediction"])
    for key in ("coulomb", "mild_stiction", "stiction"):
        h = out[key]
        print(f"{key:>14}: error amplitude {h['amplitude']:.3g} rad, period "
              f"{h['period']:.3g} s ({h['crossings']} crossings in the last 20 s)")

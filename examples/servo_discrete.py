"""The servo's position loop with its PID run by a 1 kHz digital controller (ZOH), on the
continuous plant, against python-control's sampled-data loop feedback(c2d(P) c2d(C)):
at the sample instants the two agree to the integration's accuracy.

Plant: J theta'' + b theta' = tau (J = 0.01, b = 0.1); C(s) = 20 + 5/s + 2 s/(1 + 0.01 s).
"""

from __future__ import annotations

import control
import numpy as np

import dynsim as ds
from dynsim import examples

KP, KI, KD, TF, DT = 20.0, 5.0, 2.0, 0.01, 1e-3


def plant():
    ex = examples.position_servo()
    return ex.ss, ex.values


def run(t_end: float = 2.0) -> dict:
    servo, vals = plant()
    pid = ds.PID(kp=KP, ki=KI, kd=KD, Tf=TF)
    loop = ds.feedback(servo, ds.Discrete(pid, DT))
    T = np.arange(0, round(t_end / DT) + 1) * DT
    res = loop.simulate(t_end, x0={n: 0.0 for n in loop.state_names}, params=vals,
                        inputs={"r": 1.0}, rtol=1e-10, atol=1e-12, t_eval=T)
    P = servo.linearize(params=vals).to_control()[0, 0]
    s = control.tf("s")
    C = KP + KI / s + KD * s / (1 + TF * s)
    sampled = control.feedback(control.c2d(control.ss(P), DT, "zoh")
                               * control.c2d(control.ss(C), DT, "zoh"), 1)
    ref = control.step_response(sampled, T)
    return {"t": T, "theta": res["plant.theta"], "reference": ref.outputs,
            "max_difference": float(np.max(np.abs(res["plant.theta"] - ref.outputs))),
            "samples": res.stats["samples"], "step_info": res.step_info("plant.theta")}


if __name__ == "__main__":
    out = run()
    print(f"{out['samples']} samples; at the sample instants dynsim and python-control "
          f"differ by {out['max_difference']:.1e} rad")
    info = out["step_info"]
    print(f"overshoot {info['Overshoot']:.1f} %, settling {info['SettlingTime']:.3f} s")

"""An inverted pendulum on a cart, stabilized by LQR designed on its linearization and run
on the full nonlinear model: from 20 degrees it recovers; with the cart's force limited to
F_max, beyond a certain initial angle it falls (the region of attraction is finite).

Cart of mass M at x, a pendulum of mass m at distance l, theta from the upright:
T = (M + m) x'^2 / 2 + m l x' theta' cos(theta) + m l^2 theta'^2 / 2, V = m g l cos(theta),
the force F on the cart. LQR: Q = diag(x: 1, theta: 10, x': 1, theta': 1), R = 0.01.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

import dynsim as ds

VALUES_NAMES = ("M", "m", "l", "g")


def plant():
    x, th = ds.coordinates("x theta")
    M, m, l, g = ds.parameters("M m l g", positive=True)
    F = ds.inputs("F")
    xd, thd = x.diff(ds.t), th.diff(ds.t)
    T = (M + m) * xd**2 / 2 + m * l * xd * thd * sp.cos(th) + m * l**2 * thd**2 / 2
    V = m * g * l * sp.cos(th)
    ss = ds.Lagrangian(T, V, forces={x: F}, coordinates=[x, th]).equations().state_space()
    return ss.named("cart"), {M: 1.0, m: 0.2, l: 0.5, g: 9.81}


def closed_loop(f_max: float | None = None):
    """The cart under LQR about the upright, the force limited to +-f_max if given."""
    cart, vals = plant()
    lin = cart.linearize(x0={}, params=vals)  # the upright equilibrium, theta = 0
    K = ds.design.lqr(lin, Q={"x": 1.0, "theta": 10.0, "x_dot": 1.0, "theta_dot": 1.0},
                      R=[[0.01]])
    if f_max is None:
        return ds.state_feedback(cart, K), vals, lin, K
    u = ds.inputs("act.u")
    act = ds.Static({"F": ds.saturation(u, -f_max, f_max)}, [u], name="act")
    conns = [(f"K.{n}", f"cart.{n}") for n in cart.state_names]
    conns += [("act.u", "K.F"), ("cart.F", "act.F")]
    return ds.interconnect([cart, K, act], connections=conns), vals, lin, K


def recovers(loop, vals, theta0_deg: float, t_end: float = 8.0) -> bool:
    x0 = {n: 0.0 for n in loop.state_names}
    x0["theta"] = np.radians(theta0_deg)
    res = loop.simulate(t_end, x0=x0, params=vals, t_eval=np.linspace(0, t_end, 401))
    th = res["theta"]
    return bool(res.status == "ok" and np.all(np.abs(th) < np.pi / 2)
                and abs(th[-1]) < 1e-3)


def run(f_max: float = 20.0) -> dict:
    loop, vals, lin, K = closed_loop()
    res = loop.simulate(5.0, x0={**{n: 0.0 for n in loop.state_names},
                                 "theta": np.radians(20.0)}, params=vals,
                        t_eval=np.linspace(0, 5, 501))
    limited, vals_l, _, _ = closed_loop(f_max)
    angles = np.arange(5.0, 61.0, 5.0)
    ok = [recovers(limited, vals_l, a) for a in angles]
    largest = max([a for a, good in zip(angles, ok, strict=True) if good], default=0.0)
    return {"open_loop": lin.stability(), "res": res, "angles": angles, "recovers": ok,
            "largest_recovered": largest, "loop": loop, "vals": vals, "lin": lin, "K": K}


if __name__ == "__main__":
    out = run()
    print("open loop about the upright:", out["open_loop"])
    print(f"from 20 deg: theta(5 s) = {out['res']['theta'][-1]:.2e} rad")
    for a, good in zip(out["angles"], out["recovers"], strict=True):
        print(f"  theta0 = {a:4.0f} deg, |F| <= 20 N: {'recovers' if good else 'falls'}")

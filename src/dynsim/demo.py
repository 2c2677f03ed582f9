"""``make demo``: a damped, torque-driven pendulum from its energies to its simulated motion."""

from __future__ import annotations

import numpy as np
import sympy as sp

from .core.printing import text
from .core.signals import step
from .examples import pendulum


def _section(title: str) -> None:
    print("\n" + title + "\n" + "-" * len(title))


def main() -> None:
    ex = pendulum()
    model = ex.model
    print("dynsim demo: a point mass m on a rod l, viscous damping c, applied torque tau")
    _section("1. Energies")
    print(f"T = {text(model.T)}\nV = {text(model.V)}\nD = {text(model.D)}\n"
          f"Q_theta = {text(model.forces[ex.theta])}")
    _section("2. Lagrange's equation, step by step")
    print(model.derivation())
    eom = model.equations()
    _section("3. Equation of motion")
    print(eom)
    print(f"mass matrix M = {text(eom.mass_matrix[0, 0])}, forcing F = {text(eom.forcing[0])}")
    _section("4. State space x' = f(x, u)")
    ss = eom.state_space()
    print(ss)
    _section("5. Equilibria (tau = 0)")
    eqs = ss.equilibria(inputs={ex.tau: 0})
    print(eqs)
    _section("6. Linear model about the hanging equilibrium theta = 0 (symbolic)")
    lin = ss.linearize(x0={ex.theta: 0})
    print(lin)
    print("stability for all positive parameters:", lin.stability())
    values = ", ".join(f"{k} = {v}" for k, v in ex.values.items())
    _section(f"7. Stability and modes with {values}")
    for eq in eqs:
        th0 = eq[ex.theta]
        lm = ss.linearize(x0={ex.theta: th0}, params=ex.values)
        print(f"theta = {text(th0)}: {lm.stability()}")
        for mode in lm.modes():
            print("   ", mode)
    lm = ss.linearize(params=ex.values)
    _section("8. Transfer function theta(s)/tau(s) about theta = 0")
    print(sp.pretty(lm.transfer_function(input=ex.tau, output="theta")))
    _section("9. Simulation: released from 60 degrees, a 0.5 N m torque step at t = 3 s")
    times = np.linspace(0, 6, 13)
    res = ss.simulate(6, x0={ex.theta: np.pi / 3, "theta_dot": 0.0},
                      inputs={ex.tau: step(0.5, at=3.0)}, params=ex.values,
                      rtol=1e-9, atol=1e-12, t_eval=times)
    print(f"{'t':>6} {'theta':>10} {'theta_dot':>10} {'tau':>6}")
    for k, tk in enumerate(res.t):
        print(f"{tk:6.2f} {res['theta'][k]:10.5f} {res['theta_dot'][k]:10.5f} "
              f"{res['tau'][k]:6.2f}")
    held = np.arcsin(0.5 / (ex.values[ex.m] * ex.values[ex.g] * ex.values[ex.l]))
    st = res.stats
    print(f"(settles towards theta = asin(tau/(m g l)) = {held:.5f}; {st['method']}, "
          f"{st['steps']} steps, {st['rhs_evaluations']} right-hand sides, compile "
          f"{st['compile_time']:.2f} s{' (cached)' if st['compile_cached'] else ''}, "
          f"integration {st['integration_time'] * 1e3:.2f} ms)")


if __name__ == "__main__":
    main()

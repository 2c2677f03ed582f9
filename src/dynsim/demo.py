"""``make demo``: a damped, torque-driven pendulum from its energies to its stability."""

from __future__ import annotations

import sympy as sp

from .examples import pendulum
from .report.printing import text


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


if __name__ == "__main__":
    main()

"""Shared checks: exact symbolic identity and reference models built independently."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import sympy as sp

from dynsim import examples

#: the adaptive methods a hybrid or event test runs under. `make test` runs the default
#: (auto: DOP853 and Radau by stiffness) and Radau; the explicit methods alone are in
#: `make test-slow`, which CI runs: each run compiles its model (about 1.4 s of gcc), the
#: most of `make test`'s time until the solver runtime is compiled once (issue 26)
METHODS = [pytest.param("RK45", marks=pytest.mark.slow),
           pytest.param("DOP853", marks=pytest.mark.slow), "Radau", "auto"]


def same(a, b) -> bool:
    """Exact check: the symbolic difference simplifies to zero."""
    if isinstance(a, sp.MatrixBase) or isinstance(b, sp.MatrixBase):
        a, b = sp.Matrix(a), sp.Matrix(b)
        return a.shape == b.shape and all(sp.simplify(x - y) == 0 for x, y in zip(a, b))
    return sp.simplify(sp.sympify(a) - sp.sympify(b)) == 0


def n_link_pendulum(n: int):
    """(coordinates, masses, lengths, g, T, V) of dynsim.examples.n_link_pendulum(n)."""
    ex = examples.n_link_pendulum(n)
    return ex.q, ex.m, ex.l, ex.g, ex.T, ex.V


def kane_n_link_pendulum(n: int):
    """The same pendulum built independently with sympy.physics.mechanics (Kane's method).

    Returns (q, u, m, l, g, mass_matrix, forcing, kane) with M u' = F in Kane's symbols.
    """
    import sympy.physics.mechanics as me

    q = me.dynamicsymbols(f"q0:{n}")
    u = me.dynamicsymbols(f"u0:{n}")
    m = sp.symbols(f"m0:{n}")
    l = sp.symbols(f"l0:{n}")
    g = sp.Symbol("g")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O
    bodies, loads = [], []
    for i in range(n):
        Ai = N.orientnew(f"A{i}", "Axis", [q[i], N.z])
        Ai.set_ang_vel(N, u[i] * N.z)
        Pi = P.locatenew(f"P{i}", l[i] * Ai.x)  # N.x points down
        Pi.v2pt_theory(P, N, Ai)
        bodies.append(me.Particle(f"Pa{i}", Pi, m[i]))
        loads.append((Pi, m[i] * g * N.x))
        P = Pi
    kane = me.KanesMethod(N, q_ind=q, u_ind=u,
                          kd_eqs=[qi.diff() - ui for qi, ui in zip(q, u)])
    kane.kanes_equations(bodies, loads)
    return q, u, m, l, g, kane.mass_matrix, kane.forcing, kane


def assert_power_balance(net, x0, inputs, params, t_end=2.0, tol=1e-5):
    """Along a simulated motion, stored energy changes by the work supplied minus the
    energy dissipated: E(t) - E(0) = int (P_supplied - P_dissipated) dt (trapezoidal
    rule on a fine grid, so the check resolves to about 1e-6 of the energy)."""
    import numpy as np
    from scipy.integrate import cumulative_trapezoid

    p = net.power()
    ss = net.state_space(outputs={"E": net.energy(), "Ps": p["supplied"], "Pd": p["dissipated"]})
    te = np.linspace(0, t_end, 40001)
    res = ss.simulate(t_end, x0=x0, inputs=inputs, params=params, t_eval=te, rtol=1e-10,
                      atol=1e-12)
    work = cumulative_trapezoid(res["Ps"] - res["Pd"], te, initial=0.0)
    scale = np.max(np.abs(res["E"])) + 1e-12
    assert np.max(np.abs(res["E"] - res["E"][0] - work)) / scale < tol


def chain_eigenvalues(n: int, m: float = 1.0, k: float = 100.0, c: float = 0.5):
    """The closed-form eigenvalues of ``examples.mass_chain(n)``: K = k T, C = c T with T's
    eigenvalues lam_j = 2 - 2 cos((2j - 1) pi / (2n + 1)); each mode m s^2 + c lam s + k lam
    = 0. Sorted by sort_complex."""
    lam = 2 - 2 * np.cos((2 * np.arange(1, n + 1) - 1) * np.pi / (2 * n + 1))
    roots = [np.roots([m, c * x, k * x]) for x in lam]
    return np.sort_complex(np.concatenate(roots))


def public_examples() -> list[str]:
    """The names of dynsim.examples' public functions (those defined there): what the
    example tests parametrize over, so that a new example cannot be left out."""
    return sorted(name for name, fn in inspect.getmembers(examples, inspect.isfunction)
                  if fn.__module__ == examples.__name__ and not name.startswith("_"))


def switched_capacitor_stage(V, C1, C2, R, T, periods) -> list[float]:
    """dynsim.examples.switched_capacitor() exactly: S1 charges C1 to V over [0, 0.4 T) of
    each period, S2 joins it to C2 (loaded by R) over [0.5 T, 0.9 T), sharing the charge
    at its closing; C2's voltage at each period's end, from C2 at 0."""
    import math

    v2, out = 0.0, []
    for _ in range(periods):
        v2 *= math.exp(-0.5 * T / (R * C2))
        v = (C1 * V + C2 * v2) / (C1 + C2) * math.exp(-0.4 * T / (R * (C1 + C2)))
        v2 = v * math.exp(-0.1 * T / (R * C2))
        out.append(v2)
    return out

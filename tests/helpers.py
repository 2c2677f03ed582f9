"""Shared checks: exact symbolic identity and reference models built independently."""

from __future__ import annotations

import sympy as sp

import dynsim as ds


def same(a, b) -> bool:
    """Exact check: the symbolic difference simplifies to zero."""
    if isinstance(a, sp.MatrixBase) or isinstance(b, sp.MatrixBase):
        a, b = sp.Matrix(a), sp.Matrix(b)
        return a.shape == b.shape and all(sp.simplify(x - y) == 0 for x, y in zip(a, b))
    return sp.simplify(sp.sympify(a) - sp.sympify(b)) == 0


def n_link_pendulum(n: int):
    """Planar n-link pendulum of point masses m_i on massless rods l_i, angles from the
    downward vertical: T = sum m_i |v_i|^2 / 2, V = -sum m_i g y_i (y down positive)."""
    t = ds.t
    qs = ds.coordinates([f"q{i}" for i in range(n)])
    ms = ds.parameters([f"m{i}" for i in range(n)])
    ls = ds.parameters([f"l{i}" for i in range(n)])
    g = ds.parameters("g")
    x = y = vx = vy = sp.S.Zero
    T = V = sp.S.Zero
    for i in range(n):
        x += ls[i] * sp.sin(qs[i])
        y += ls[i] * sp.cos(qs[i])
        vx += ls[i] * sp.cos(qs[i]) * qs[i].diff(t)
        vy += -ls[i] * sp.sin(qs[i]) * qs[i].diff(t)
        T += ms[i] * (vx**2 + vy**2) / 2
        V += -ms[i] * g * y
    return qs, ms, ls, g, T, V

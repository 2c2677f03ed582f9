"""n-link pendulum accelerations against sympy.physics.mechanics (Kane's method)."""

from __future__ import annotations

import numpy as np
import pytest

import dynsim as ds
from tests.helpers import kane_n_link_pendulum, n_link_pendulum


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_n_link_pendulum_accelerations_agree_with_kane(n):
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    eom = ds.Lagrangian(T, V).equations()
    q, u, m, l, gk, MK, FK, _ = kane_n_link_pendulum(n)
    rng = np.random.default_rng(n)
    for _ in range(3):
        qv, uv = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        mv, lv = rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, n)
        ours = {**dict(zip(qs, qv)), **{qi.diff(ds.t): ui for qi, ui in zip(qs, uv)},
                **dict(zip(ms, mv)), **dict(zip(ls, lv)), g: 9.81}
        ref = {**dict(zip(q, qv)), **dict(zip(u, uv)), **dict(zip(m, mv)), **dict(zip(l, lv)),
               gk: 9.81}
        a = np.linalg.solve(np.array(eom.mass_matrix.subs(ours), dtype=float),
                            np.array(eom.forcing.subs(ours), dtype=float).ravel())
        b = np.linalg.solve(np.array(MK.subs(ref), dtype=float),
                            np.array(FK.subs(ref), dtype=float).ravel())
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)

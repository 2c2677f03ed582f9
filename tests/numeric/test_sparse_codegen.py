"""Code generation by the model's structure (issue 10): the Jacobian from the entries a
state appears in, a diagonal mass block solved by division, a large model's equations in a
unit of their own. Each path must give what the dense one gives."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples
from dynsim.contract.model import contract_of
from dynsim.numeric import codegen, statements, structure

from ..helpers import chain_eigenvalues


def chain(n, coupled=False):
    ex = examples.mass_chain(n, relative=coupled)
    return ex.net.state_space(), ex.values


def test_the_sparse_jacobian_is_the_models_jacobian_and_radau_follows_it():
    ss, values = chain(6)
    code = codegen.generate(contract_of(ss), [], {})
    # only the entries a state appears in are written (a chain: a few per row)
    assert code.jacobian_source.count("J[") < 0.3 * len(ss.states) ** 2
    lin = ss.linearize(x0={x: 0.0 for x in ss.state_names}, u0={ss.inputs[0]: 0.0},
                       params=values)
    eig = np.sort_complex(np.linalg.eigvals(np.array(lin.A, dtype=float)))
    np.testing.assert_allclose(eig, chain_eigenvalues(6), rtol=1e-10)
    x0 = {x: 0.0 for x in ss.state_names}
    a = ss.simulate(2.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, method="Radau",
                    rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 2, 21))
    b = ss.simulate(2.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, method="RK45",
                    rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 2, 21))
    np.testing.assert_allclose(a.states, b.states, atol=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("coupled", [False, True], ids=["diagonal", "coupled"])
def test_a_diagonal_or_coupled_mass_block_gives_the_same_motion(coupled):
    ss, values = chain(4, coupled=coupled)
    code = codegen.generate(contract_of(ss), [], {})
    assert f"#define EB_DIAGONAL {int(not coupled)}" in code.source
    x0 = {x: 0.0 for x in ss.state_names}
    res = ss.simulate(3.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, rtol=1e-10,
                      atol=1e-12, t_eval=np.linspace(0, 3, 31))
    # against SciPy on the same first-order model, evaluated from the symbolic equations
    from scipy.integrate import solve_ivp

    E, phi = ss.implicit
    sub = {**values, ss.inputs[0]: 1.0}
    f = sp.lambdify([ss.states], sp.Matrix(E).subs(sub).LUsolve(sp.Matrix(phi).subs(sub)))
    ref = solve_ivp(lambda t, x: np.ravel(f(x)), (0, 3), np.zeros(len(ss.states)),
                    rtol=1e-11, atol=1e-13, t_eval=np.linspace(0, 3, 31))
    np.testing.assert_allclose(res.states, ref.y.T, atol=1e-8)


@pytest.mark.slow
def test_large_equations_in_their_own_unit_give_the_same_motion(monkeypatch):
    ss, values = chain(5)
    x0 = {x: 0.0 for x in ss.state_names}
    opts = dict(x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, rtol=1e-9, atol=1e-12,
                t_eval=np.linspace(0, 2, 41))
    inline = ss.simulate(2.0, **opts)
    assert codegen.generate(contract_of(ss), [], {}).equations_source == ""
    monkeypatch.setattr(codegen, "SPLIT_EQUATIONS", 0)
    code = codegen.generate(contract_of(ss), [], {})
    assert "void model_phi" in code.equations_source
    split, _ = chain(5)  # a new model: a new compiled library
    res = split.simulate(2.0, **opts)
    assert res.stats["compile_cached"] is False
    # the same model: -O1 and -O2 (no contraction, no fast-math) may round a last digit
    # apart (libm calls, inlining), which the step-size control can amplify; the motions
    # agree to the tolerance (each build is itself deterministic)
    np.testing.assert_allclose(res.states, inline.states, rtol=1e-6, atol=1e-9)


def random_network(seed: int, n: int = 30, coupled: bool = False):
    """n masses on random springs and dampers: each node tied to one of the three before it
    (or the ground), plus springs closing loops between nodes a few apart (a lumped model's
    locality: a band, but not a chain's), forces at two."""
    rng = np.random.default_rng(seed)
    net = ds.Network(f"random{seed}{'c' if coupled else ''}")
    values = {}
    for i in range(1, n + 1):
        m, k, c = ds.parameters(f"m{i} k{i} c{i}")
        other = "ground" if i == 1 else rng.choice(
            ["ground", *[f"x{j}" for j in range(max(1, i - 3), i)]])
        net.add(ds.Mass(m, f"x{i}", name=f"M{i}"), ds.Spring(k, f"x{i}", other, name=f"K{i}"),
                ds.Damper(c, f"x{i}", other, name=f"C{i}"))
        values.update({m: rng.uniform(0.5, 2.0), k: rng.uniform(50, 500), c: rng.uniform(0.1, 2)})
    for q in range(4):
        a = int(rng.integers(1, n - 4))
        b = a + int(rng.integers(2, 5))
        k = ds.parameters(f"kl{q}")
        net.add(ds.Spring(k, f"x{a}", f"x{b}", name=f"L{q}"))
        values[k] = rng.uniform(10, 100)
    if coupled:
        net.measure("x3", relative_to="x2")
    F = ds.inputs("F1 F2")
    net.add(ds.Force(F[0], f"x{n}", name="push"), ds.Force(F[1], "x1", name="pull"))
    return net, values, F


@pytest.mark.parametrize("seed,coupled", [(1, False), (2, False), (3, True)],
                         ids=["tree1", "tree2", "coupled-mass-block"])
@pytest.mark.slow
def test_band_and_dense_newton_matrices_give_the_same_radau_motion(monkeypatch, seed, coupled):
    """Radau's Newton matrices factored as band matrices (reverse Cuthill-McKee order,
    partial pivoting) give the motion the dense LU gives, on random networks: a property
    of the linear algebra, independent of the model."""
    net, values, F = random_network(seed, coupled=coupled)
    ss = net.state_space()
    code = codegen.generate(contract_of(ss), [], {})
    assert "#define JBAND 1" in code.source
    band = codegen.newton_band(len(ss.states), [(0, 0)], [], [], True)
    assert band is not None and band.kl == band.ku == 0  # a diagonal pattern: no band
    x0 = {x: 0.01 * (i % 3) for i, x in enumerate(ss.state_names)}
    opts = dict(x0=x0, params=values, inputs={F[0]: 1.0, F[1]: lambda t: np.sin(3 * t)},
                method="Radau", rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 2, 21))
    banded = ss.simulate(2.0, **opts)
    monkeypatch.setattr(structure, "BAND_MIN_STATES", 10**9)
    dense_ss = random_network(seed, coupled=coupled)[0].state_space()
    assert "#define JBAND 0" in codegen.generate(contract_of(dense_ss), [], {}).source
    dense = dense_ss.simulate(2.0, **opts)
    assert banded.status == dense.status == "ok"
    # the same Newton matrices up to rounding: about the same steps and Newton iterations
    # per step (a wrong factor would still converge, but in more iterations and with more
    # rejected steps). Not exactly the same: the factors differ in their last digits, and
    # so may the generated sums' term order (the backend symbols' private names depend on
    # what the process built before), which the step-size control can amplify.
    b, d = banded.stats, dense.stats
    assert b["steps"] == pytest.approx(d["steps"], rel=0.05)
    assert (b["rhs_evaluations"] / b["steps"]
            == pytest.approx(d["rhs_evaluations"] / d["steps"], rel=0.05))
    assert b["rejected_steps"] <= 1.5 * d["rejected_steps"] + 5
    np.testing.assert_allclose(banded.states, dense.states, rtol=1e-7, atol=1e-9)
    rk = ss.simulate(2.0, **{**opts, "method": "DOP853"})
    np.testing.assert_allclose(banded.states, rk.states, rtol=1e-7, atol=1e-9)


def test_the_chain_is_factored_in_a_narrow_band():
    ss = examples.mass_chain(40).net.state_space()
    code = codegen.generate(contract_of(ss), [], {})
    # x_i' = v_i folds out of the Newton system (z_x = (r_x + z_v) / gamma), and v_i' holds
    # x_{i-1..i+1}, v_{i-1..i+1}: the 40 velocities' matrix is tridiagonal (unfolded, the
    # 80 states have a band of 3 each side in reverse Cuthill-McKee order, n in x.., v..)
    assert "#define JBAND 1" in code.source and "#define JRED 40 " in code.source
    assert "#define JKL 1" in code.source and "#define JKU 1" in code.source
    band = codegen.newton_band(80, [(i, j) for i in range(80) for j in range(80)
                                    if abs(i - j) <= 3], [], [], True)
    assert band is not None and band.kl == band.ku == 3 and not band.positions


def test_grouping_by_the_varying_factors_is_an_exact_rewrite():
    """grouped(e) = e identically: sum_k c_k f = f sum_k c_k, with f the factors that vary
    during a run (states x[i], inputs, modes) and c_k the parameters p[k] and numbers."""
    import symengine as se

    x0, x1, p0, p1, p2 = se.symbols("x[0] x[1] p[0] p[1] p[2]")
    e = (p0 * p1 * se.cos(x0) * x1 + p0 * p2 * se.cos(x0) * x1 + 3 * p0 * se.cos(x0) * x1
         - p1 * se.sin(x1) + 2 * p1 * se.sin(x1) * p2 + p0 + p1 * p2)
    g = codegen.grouped(e)
    assert se.expand(g - e) == 0
    # one term per varying part: cos(x0) x1 (p0 (3 + p1 + p2)), sin(x1) p1 (2 p2 - 1)
    assert sum(1 for a in g.args if x0 in a.free_symbols) == 1
    assert sum(1 for a in g.args if x1 in a.free_symbols) == 2
    # the n-link pendulum's equations: every entry, exactly
    from tests.helpers import n_link_pendulum

    qs, ms, ls, gr, T, V = n_link_pendulum(4)
    ss = ds.Lagrangian(T, V, coordinates=qs).equations().state_space()
    model = contract_of(ss)
    pr = codegen._Printer(model, codegen._parameters(model, []))
    for e in [*model.phi, *model.E.values()]:
        c = pr.c(e)
        assert se.expand(codegen.grouped(c) - c) == 0


@pytest.mark.slow
def test_split_blocks_and_a_library_without_the_jacobian_give_the_same_motion(monkeypatch):
    """Large blocks become functions of about SPLIT_NODES nodes, each with its own common
    subexpressions; an explicit method's library leaves the analytic Jacobian out (forward
    differences should anything ask); a Radau run builds the one with it. The motions agree
    with the one-block, full library (the 6-link pendulum, a dense mass matrix)."""
    from tests.helpers import n_link_pendulum

    def model():
        qs, ms, ls, g, T, V = n_link_pendulum(6)
        ss = ds.Lagrangian(T, V, coordinates=qs).equations().state_space()
        vals = {**{m: 1.0 for m in ms}, **{l: 0.5 + 0.1 * i for i, l in enumerate(ls)},
                g: 9.81}
        return ss, vals

    ss, vals = model()
    x0 = {n: (0.2 * (i % 3) if i < 6 else 0.0) for i, n in enumerate(ss.state_names)}
    opts = dict(x0=x0, params=vals, rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 1, 11))
    whole = ss.simulate(1.0, method="Radau", **opts)
    assert "model_phi_part" not in codegen.generate(contract_of(ss), [], {}).equations_source
    monkeypatch.setattr(statements, "SPLIT_NODES", 200)
    monkeypatch.setattr(codegen, "LAZY_JACOBIAN_STATES", 0)  # (small models get it at once)
    split, _ = model()
    code = codegen.generate(contract_of(split), [], {}, jacobian=False)
    assert "#define HAVE_JACOBIAN 0" in code.source and code.jacobian_source == ""
    assert "model_phi_part1" in code.source + code.equations_source
    rk = split.simulate(1.0, method="DOP853", **opts)
    assert rk.stats["jacobian_evaluations"] == 0
    radau = split.simulate(1.0, method="Radau", **opts)  # now with its Jacobian
    assert radau.stats["compile_cached"] is False and radau.stats["jacobian_evaluations"] > 0
    np.testing.assert_allclose(radau.states, whole.states, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rk.states, whole.states, rtol=1e-7, atol=1e-9)


def test_the_filled_pattern_holds_every_entry_of_the_factors():
    """On random sparse patterns, LU without pivoting of the matrix in the minimum-degree
    order puts every nonzero of L and U inside the pattern _sparse_of computed (and the
    factors multiply back to the matrix): the symbolic factorization misses no fill."""
    rng = np.random.default_rng(7)
    checked = 0
    for trial in range(20):
        n = int(rng.integers(8, 60))
        rows = {i: {i} for i in range(n)}
        for _ in range(int(rng.integers(n, 3 * n))):
            i, j = (int(v) for v in rng.integers(0, n, 2))
            rows[i].add(j)
        band = codegen._sparse_of(list(range(n)), rows)
        if band is None:
            continue  # too much fill for this pattern: a dense LU is chosen instead
        lu = band.lu
        new = {s: k for k, s in enumerate(band.order)}
        A = np.zeros((n, n))
        for i, cols in rows.items():
            for j in cols:
                A[new[i], new[j]] = rng.uniform(-1, 1)
        A += np.diag(np.abs(A).sum(axis=1) + 1.0)  # diagonally dominant: no pivoting needed
        LU = A.copy()
        for k in range(n):
            LU[k + 1:, k] /= LU[k, k]
            LU[k + 1:, k + 1:] -= np.outer(LU[k + 1:, k], LU[k, k + 1:])
        inside = np.zeros((n, n), dtype=bool)
        for r in range(n):
            inside[r, list(lu.cols[lu.rowptr[r]:lu.rowptr[r + 1]])] = True
            assert lu.cols[lu.diag[r]] == r
        assert not np.any((np.abs(LU) > 1e-300) & ~inside), f"fill outside, trial {trial}"
        L, U = np.tril(LU, -1) + np.eye(n), np.triu(LU)
        np.testing.assert_allclose(L @ U, A, atol=1e-12)
        checked += 1
    assert checked >= 10


@pytest.mark.slow
def test_a_star_network_is_factored_sparsely_and_moves_as_with_dense_lu(monkeypatch):
    """The hub-and-spokes network has no narrow band; its Newton matrix (after the fold,
    an arrow) is factored on its filled pattern, with no fill: the same steps, Newton
    iterations and motion as with the dense LU."""
    ex = examples.star_network(40)
    ss, values, F = ex.net.state_space(), ex.values, ex.F
    code = codegen.generate(contract_of(ss), [], {})
    assert "#define JSPARSE 1" in code.source and "#define JRED 41 " in code.source
    # the arrow of 41 velocities: 41 diagonal entries and 40 in the hub's row and column
    assert "#define SNNZ 121 " in code.source
    opts = dict(x0={x: 0.0 for x in ss.state_names}, params=values, inputs={F: 1.0},
                method="Radau", rtol=1e-8, atol=1e-12, t_eval=np.linspace(0, 0.2, 21))
    sparse = ss.simulate(0.2, **opts)
    monkeypatch.setattr(structure, "BAND_MIN_STATES", 10**9)
    dense_ex = examples.star_network(40, "dense")
    dense_ss, F2 = dense_ex.net.state_space(), dense_ex.F
    assert "#define JBAND 0" in codegen.generate(contract_of(dense_ss), [], {}).source
    dense = dense_ss.simulate(0.2, **{**opts, "inputs": {F2: 1.0}})
    assert sparse.status == dense.status == "ok"
    s, d = sparse.stats, dense.stats
    assert s["steps"] == pytest.approx(d["steps"], rel=0.05)
    assert (s["rhs_evaluations"] / s["steps"]
            == pytest.approx(d["rhs_evaluations"] / d["steps"], rel=0.05))
    scale = np.max(np.abs(dense.states), axis=0) + 1e-12
    assert np.max(np.abs(sparse.states - dense.states) / scale) < 1e-6
    exact = ss.simulate(0.2, **{**opts, "method": "expm"})
    assert np.max(np.abs(sparse.states - exact.states) / scale) < 1e-6


@pytest.mark.slow
def test_a_first_order_star_circuit_is_factored_sparsely_and_follows_the_exact_response():
    """An RC star (a hub node with a capacitor, 40 spokes of a resistor to a grounded
    capacitor and a leak): first-order rows, nothing to fold, an arrow Newton matrix. Radau
    on the sparse factors follows the exact (matrix-exponential) response to its tolerance."""
    n = 40
    R, C, Rl = ds.parameters("R C Rl")
    u = ds.inputs("u")
    net = ds.Network("rcstar").add(ds.VoltageSource(u, "src", name="V"),
                                   ds.Resistor(R, "src", "hub", name="Rin"),
                                   ds.Capacitor(C, "hub", name="Chub"))
    for i in range(1, n + 1):
        net.add(ds.Resistor(R * (1 + sp.Rational(i, n)), "hub", f"n{i}", name=f"R{i}"),
                ds.Capacitor(C, f"n{i}", name=f"C{i}"), ds.Resistor(Rl, f"n{i}", name=f"L{i}"))
    ss = net.state_space()
    code = codegen.generate(contract_of(ss), [], {})
    assert "#define JSPARSE 1" in code.source and "#define JRED 0 " in code.source
    values = {R: 10.0, C: 1e-6, Rl: 1e3}
    opts = dict(x0={x: 0.0 for x in ss.state_names}, params=values,
                inputs={u: ds.signals.step(1.0, at=1e-4)}, t_eval=np.linspace(0, 2e-3, 41))
    radau = ss.simulate(2e-3, method="Radau", rtol=1e-9, atol=1e-12, **opts)
    exact = ss.simulate(2e-3, method="expm", **opts)
    assert radau.status == "ok"
    assert np.max(np.abs(radau.states - exact.states)) < 1e-7


def test_block_lower_triangular_mass_blocks_are_split_at_every_boundary():
    """A boundary b splits the pattern when no row above b reaches column b or beyond: the
    sensitivity model's E (E on the diagonal, K below) splits into its 2 x 2 blocks."""
    from dynsim.numeric.codegen import _triangular_blocks
    assert _triangular_blocks([[0, 1], [0, 1], [0, 2, 3], [1, 2, 3]]) == [0, 2, 4]
    assert _triangular_blocks([[0], [0, 1], [1, 2]]) == [0, 1, 2, 3]
    assert _triangular_blocks([[0, 2], [1], [0, 2]]) == [0, 3]  # (0, 2) couples across
    assert _triangular_blocks([[1], [0]]) == [0, 2]


@pytest.mark.slow
def test_a_block_triangular_mass_matrix_gives_the_dense_factorization_s_motion():
    """Two uncoupled double pendulums in one model (block-diagonal mass matrix, factored by
    blocks) move as each alone does, to the integration tolerance."""
    import numpy as np
    import sympy as sp

    import dynsim as ds

    def double(names):
        q = ds.coordinates(names)
        x = y = vx = vy = T = V = 0
        for qi in q:
            x, y = x + sp.sin(qi), y + sp.cos(qi)
            vx, vy = vx + sp.cos(qi) * qi.diff(ds.t), vy - sp.sin(qi) * qi.diff(ds.t)
            T, V = T + (vx**2 + vy**2) / 2, V - 9.81 * y
        return q, T, V

    qa, Ta, Va = double("a0 a1")
    qb, Tb, Vb = double("b0 b1")
    both = ds.Lagrangian(Ta + Tb, Va + Vb, coordinates=[*qa, *qb]).equations().state_space()
    one = ds.Lagrangian(Ta, Va, coordinates=qa).equations().state_space()
    t = np.linspace(0, 3, 31)
    start = {qa[0]: 1.0, qa[1]: 0.5, "a0_dot": 0.0, "a1_dot": 0.0}
    res = both.simulate(3.0, x0={**start, qb[0]: -0.3, qb[1]: 2.0, "b0_dot": 0.0,
                                 "b1_dot": 0.0}, rtol=1e-11, atol=1e-12, t_eval=t)
    alone = one.simulate(3.0, x0=start, rtol=1e-11, atol=1e-12, t_eval=t)
    np.testing.assert_allclose(res["a1"], alone["a1"], atol=1e-8)

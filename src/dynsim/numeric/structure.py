"""The structure of Radau's Newton matrices and of the mass matrix.

The Jacobian's pattern in a bandwidth-reducing order (reverse Cuthill-McKee) for a band LU,
else a minimum-degree order and the filled pattern of a sparse LU, with the rows x_p' = x_v
of a mechanical model folded out; and the block lower triangular partition of the mass
block E_BB. Printed as the C tables the solvers read.
"""

from __future__ import annotations

import heapq
import re
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import reverse_cuthill_mckee

#: Radau's Newton matrices mu/h I - J are factored as band matrices (after a reverse
#: Cuthill-McKee ordering) from this many states on, when the band is narrow enough; below
#: it, and for wide bands, dense LU (small models keep their digits).
BAND_MIN_STATES = 32

#: A Newton matrix with no narrow band is factored as a sparse matrix (minimum-degree
#: order, diagonal pivots) when that costs at most this fraction of a dense LU's flops.
SPARSE_LU_FRACTION = 0.125


@dataclass(frozen=True)
class Band:
    """The Newton matrix's band: ``order[new] = old`` state index (over the states the
    factored matrix keeps), ``kl``/``ku`` its lower and upper bandwidths in that order;
    ``positions``/``velocities``: the rows x_p' = x_v folded out (see `newton_band`), and
    ``coupling`` the (q, p) entries of J from a kept row q to a position p. ``None`` from
    `newton_band` means dense LU of the whole matrix."""

    order: tuple[int, ...]
    kl: int
    ku: int
    positions: tuple[int, ...] = ()
    velocities: tuple[int, ...] = ()
    coupling: tuple[tuple[int, int], ...] = ()
    # no narrow band: the LU factors' filled pattern in ``order`` (see `_sparse_of`)
    lu: SparseLU | None = None


@dataclass(frozen=True)
class SparseLU:
    """The filled pattern of a sparse LU, rows in the elimination order: row i holds L's
    columns (< i), the diagonal at ``diag[i]``, then U's columns (> i), ascending, from
    ``rowptr[i]`` to ``rowptr[i + 1]``; ``flops`` estimates one factorization's cost."""

    rowptr: tuple[int, ...]
    cols: tuple[int, ...]
    diag: tuple[int, ...]
    flops: int


def _triangular_blocks(rows: list[list[int]]) -> list[int]:
    """The finest contiguous block lower triangular partition of a square pattern (row r
    holds the columns rows[r]): the boundaries 0 = b_0 < b_1 < ... < b_K = n such that no
    row above a boundary has an entry at or right of it. [0, n] when there is none."""
    n = len(rows)
    out, reach = [0], -1
    for r in range(n):
        reach = max([reach, r, *rows[r]])
        if reach == r and r + 1 < n:
            out.append(r + 1)
    return out + [n]


def _velocity_rows(phi, unit: list[int]) -> dict[int, int]:
    """Unit rows x_p' = x_v (a position whose rate is a velocity state), p -> v, with no v
    itself such a position and no two positions sharing a velocity."""
    found = {}
    for i in unit:
        m = re.fullmatch(r"x\[(\d+)\]", str(phi[i]))
        if m and int(m.group(1)) != i:
            found[i] = int(m.group(1))
    seen, out = set(), {}
    for p, v in found.items():
        if v not in found and v not in seen:
            seen.add(v)
            out[p] = v
    return out


def newton_band(nx: int, pattern, block: list[int], held, diagonal: bool,
                velocity_of: dict[int, int] | None = None) -> Band | None:
    """The band of J = E^-1 (dphi/dx - dE/dx f) in a bandwidth-reducing order.

    Rows x_p' = x_v (``velocity_of``: a mechanical model's positions) are folded out of the
    Newton system (gamma I - J) z = r, as RADAU5 does for second-order systems (Hairer and
    Wanner, Solving ODEs II, IV.8, its M1 option): gamma z_p - z_v = r_p gives z_p =
    (r_p + z_v) / gamma, and the other rows Q solve
    K z_Q = r_Q + J_QP r_P / gamma,  K = gamma I - J_QQ - J_QP Pi / gamma,
    with Pi taking z_v for z_p: half the size, and for a chain of masses a tridiagonal K.
    The fold is used when it leaves a narrow band.

    ``pattern``: the (row, state) entries of dphi/dx - dE/dx f the code writes. A diagonal
    mass block keeps that pattern; any other block E_BB couples the rows of each connected
    group of its entries (E_BB^-1 of an irreducible block is full), so every row of a group
    takes the union of the group's patterns. The order is SciPy's reverse Cuthill-McKee of
    the symmetrized pattern (George and Liu, Computer Solution of Large Sparse Positive
    Definite Systems, 1981, ch. 4); partial pivoting then needs kl extra upper diagonals
    (LAPACK's dgbtrf storage). The band is used when it is narrow: 2 (2 kl + ku + 1) <= nx,
    where its factorization costs about nx kl (2 kl + ku) flops, at most 3/8 of a dense LU's.
    """
    if nx < BAND_MIN_STATES:
        return None
    velocity_of = velocity_of or {}
    rows: list[set[int]] = [set() for _ in range(nx)]
    for i, k in pattern:
        rows[i].add(k)
    if block and not diagonal:
        parent = {i: i for i in block}

        def find(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i in block:
            for j in held[i]:
                if j in parent:
                    parent[find(i)] = find(j)
        groups: dict[int, set[int]] = {}
        for i in block:
            groups.setdefault(find(i), set()).update(rows[i])
        for i in block:
            rows[i] = set(groups[find(i)])
    if velocity_of and all(rows[p] <= {v} for p, v in velocity_of.items()):
        kept = [i for i in range(nx) if i not in velocity_of]
        band = _structure_of(kept, {q: {velocity_of.get(k, k) for k in rows[q]}
                                    for q in kept})
        if band is not None:
            coupling = tuple((q, k) for q in kept for k in sorted(rows[q])
                             if k in velocity_of)
            return Band(band.order, band.kl, band.ku, tuple(velocity_of),
                        tuple(velocity_of.values()), coupling, band.lu)
    return _structure_of(list(range(nx)), {i: rows[i] for i in range(nx)})


def _structure_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """A narrow band (partial pivoting), else a sparse LU that costs at most
    SPARSE_LU_FRACTION of a dense one, else None (dense LU)."""
    return _band_of(states, rows) or _sparse_of(states, rows)


def _sparse_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """The minimum-degree order of the symmetrized pattern and the filled pattern of its
    LU factors with diagonal pivots (George and Liu, "The evolution of the minimum degree
    ordering algorithm", SIAM Review 31, 1989): eliminating a state joins its remaining
    neighbours, so its neighbours at that moment are its row of U (and column of L). None
    when the factorization would cost more than SPARSE_LU_FRACTION of a dense LU's
    2 n^3 / 3 flops; the count stops there, so a dense pattern costs little to refuse."""
    n = len(states)
    at = {s: k for k, s in enumerate(states)}
    adj: list[set[int]] = [set() for _ in range(n)]
    for i in states:
        a = at[i]
        for k in rows[i]:
            b = at[k]
            if a != b:
                adj[a].add(b)
                adj[b].add(a)
    budget = SPARSE_LU_FRACTION * 2 * n**3 / 3
    heap = [(len(s), v) for v, s in enumerate(adj)]
    heapq.heapify(heap)
    done = [False] * n
    order: list[int] = []
    upper: list[set[int]] = [set() for _ in range(n)]
    flops = 0
    while heap:
        d, v = heapq.heappop(heap)
        if done[v] or d != len(adj[v]):
            continue  # eliminated, or its degree changed since this entry
        done[v] = True
        order.append(v)
        nb = upper[v] = adj[v]
        adj[v] = set()
        flops += 2 * len(nb) * len(nb) + len(nb)
        if flops > budget:
            return None
        for a in nb:
            s = adj[a]
            s.discard(v)
            s |= nb
            s.discard(a)
            heapq.heappush(heap, (len(s), a))
    pos = {v: k for k, v in enumerate(order)}
    lower: list[list[int]] = [[] for _ in range(n)]
    for v in order:
        for u in upper[v]:
            lower[pos[u]].append(pos[v])
    rowptr, cols, diag = [0], [], []
    for r, v in enumerate(order):
        cols += sorted(lower[r])
        diag.append(len(cols))
        cols.append(r)
        cols += sorted(pos[u] for u in upper[v])
        rowptr.append(len(cols))
    return Band(tuple(states[v] for v in order), 0, 0,
                lu=SparseLU(tuple(rowptr), tuple(cols), tuple(diag), flops))


def _band_of(states: list[int], rows: dict[int, set[int]]) -> Band | None:
    """The reverse Cuthill-McKee order of ``states`` under the pattern ``rows`` (state ->
    the states its row holds, all among ``states``) and its bandwidths, or None when wide."""
    n = len(states)
    at = {s: k for k, s in enumerate(states)}
    r = [at[i] for i in states for _ in rows[i]] + list(range(n))
    c = [at[k] for i in states for k in rows[i]] + list(range(n))
    P = sps.csr_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
    order = reverse_cuthill_mckee((P + P.T).tocsr(), symmetric_mode=True)
    new = np.empty(n, dtype=int)
    new[order] = np.arange(n)
    d = new[np.asarray(r)] - new[np.asarray(c)]  # row - column in the new order
    kl, ku = int(max(d.max(), 0)), int(max(-d.min(), 0))
    if 2 * (2 * kl + ku + 1) > n:  # wide: dense LU costs about as little (n^3 / 3 flops)
        return None
    return Band(tuple(states[int(o)] for o in order), kl, ku)


def _band_code(band: Band | None) -> str:
    def arr(name, values):
        values = list(values) or [0]
        return (f"__attribute__((unused)) static const int {name}[{len(values)}] = "
                f"{{{', '.join(map(str, values))}}};")

    # every table is defined (empty ones as {0}): the model's descriptor points at them all
    no_sparse = ["#define SNNZ 0", arr("SRP", []), arr("SCI", []), arr("SDIAG", [])]
    if band is None:
        return "\n".join([
            "#define JBAND 0\n#define JSPARSE 0\n#define JKL 0\n#define JKU 0\n"
            "#define JRED 0\n#define NJQP 0", arr("JPERM", []), *no_sparse,
            *(arr(name, []) for name in ("RPOS", "RVEL", "RPOS_OF", "JQP_R", "JQP_S",
                                         "JQP_C"))])
    vel_of = dict(zip(band.velocities, band.positions, strict=True))
    new = {s: k for k, s in enumerate(band.order)}
    lu = band.lu
    sparse = no_sparse if lu is None else [
        f"#define SNNZ {len(lu.cols)}  /* about {lu.flops} flops a factorization */",
        arr("SRP", lu.rowptr), arr("SCI", lu.cols), arr("SDIAG", lu.diag)]
    return "\n".join([
        "#define JBAND 1  /* Radau's Newton matrices by their structure */",
        f"#define JSPARSE {int(lu is not None)}  /* 1: a sparse LU, 0: a band */",
        *sparse,
        f"#define JKL {band.kl}\n#define JKU {band.ku}",
        f"#define JRED {len(band.positions)}  /* rows x_p' = x_v folded out */",
        f"#define NJQP {len(band.coupling)}",
        arr("JPERM", band.order),
        arr("RPOS", band.positions), arr("RVEL", band.velocities),
        # per kept state (band order): the position whose velocity it is, or -1
        arr("RPOS_OF", [vel_of.get(s, -1) for s in band.order]),
        arr("JQP_R", [new[q] for q, _ in band.coupling]),
        arr("JQP_S", [q for q, _ in band.coupling]), arr("JQP_C", [p for _, p in band.coupling]),
    ])

"""Stability of dx' = A dx from the eigenvalues of A: stable when every real part is
negative; unstable when one is positive, or when an eigenvalue on the imaginary axis has a
Jordan block (a free mass drifts, x = x0 + v0 t); marginal otherwise.

Three deciders: exact entries (rationals, algebraic numbers) from the characteristic
polynomial over Q or a number field (Routh-Hurwitz determinants and Sturm counts, signs
decided exactly); floating-point entries by the eigenvalues of the block-triangular form
with rounding tolerances; symbolic entries by the signs SymPy proves (eigenvalues, then
the coefficients and Hurwitz determinants of the characteristic polynomial).
Reference: Ogata, Modern Control Engineering, ch. 9; Franklin, Powell & Emami-Naeini, ch. 7.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..core.errors import ModelError, ParameterError
from ..core.symbols import s as laplace_s

# the exact stability decision (characteristic polynomial over Q or a number field) is
# taken up to this many states; it costs well under a second there
EXACT_STABILITY_STATES = 12


def _numeric_stability(A: np.ndarray) -> str:
    """Stability from floating-point eigenvalues, with tolerances from rounding.

    A is first split into its block-triangular form (the strongly connected components of
    its sparsity graph): the eigenvalues are those of the diagonal blocks, each computed on
    its own, so a slow mode is judged against its own block's size, not against a fast
    mode elsewhere (diag(1e-9, -1e7) is unstable). A backward-stable eigensolver returns
    the eigenvalues of B + E with ||E|| ~ n eps ||B||, so a real part is taken as zero
    only within tol = 100 n eps ||B|| of its block B: a slow stable mode at -1e-3 coupled
    to one at -1e7 in one block is stable (tol ~ 1e-7), not "marginal". An eigenvalue on
    the imaginary axis is harmless unless it has a Jordan block: the geometric multiplicity
    is the nullity of A - lambda I, its rank taken after row and column equilibration (a
    coupling 1e-6 beside an entry -1e7 still counts, since it is 1e-6 of its own row).

    What this can miss (exact entries avoid it: see :func:`_exact_stability`): a real part
    smaller than the rounding of its block (|Re| below ~1e-14 ||B||) is taken as zero,
    and a Jordan block whose coupling is below ~1e-12 of its row is taken as semisimple.
    """
    n = A.shape[0]
    if n == 0:
        return "stable"
    eps = np.finfo(float).eps
    w, tols, clusters = [], [], []
    for block in _diagonal_blocks(A):
        B = A[np.ix_(block, block)]
        scale = max(np.linalg.norm(B, ord=np.inf), np.finfo(float).tiny)
        wb = np.linalg.eigvals(B)
        w.extend(wb)
        tols.extend([100 * len(block) * eps * scale] * len(block))
        # a multiple eigenvalue splits by up to ~sqrt(eps) of its block
        clusters.extend([np.sqrt(eps) * scale] * len(block))
    w, tol, cluster = np.array(w), np.array(tols), np.array(clusters)
    if np.any(w.real > tol):
        return "unstable"
    if np.all(w.real < -tol):
        return "stable"
    # Eigenvalues on the imaginary axis: marginal unless one has a Jordan block
    # (geometric multiplicity, the null space of A - lambda I, below the algebraic one).
    axis = np.flatnonzero(np.abs(w.real) <= tol)
    seen: list[complex] = []
    for k in axis:
        lam = w[k]
        if any(abs(lam - s) <= cluster[k] for s in seen):
            continue
        seen.append(lam)
        alg = int(np.sum(np.abs(w - lam) <= np.maximum(cluster, cluster[k])))
        sv = np.linalg.svd(_equilibrated(A - lam * np.eye(n)), compute_uv=False)
        rank = int(np.sum(sv > 1e3 * n * eps * max(sv[0] if sv.size else 0, 1.0)))
        if n - rank < alg:
            return "unstable"
    return "marginal"


def _diagonal_blocks(A: np.ndarray) -> list[list[int]]:
    """The index sets of the diagonal blocks of A's block-triangular form (the strongly
    connected components of the graph i -> j for A[i, j] != 0)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    count, labels = connected_components(csr_matrix(A != 0), directed=True,
                                         connection="strong")
    return [list(np.flatnonzero(labels == c)) for c in range(count)]


def _equilibrated(M: np.ndarray) -> np.ndarray:
    """M scaled by powers of two so that each nonzero row, then each nonzero column, has
    largest entry about 1: the rank is unchanged, and an entry is judged against its own
    row and column rather than against the largest entry of the matrix."""
    M = np.array(M, dtype=complex)
    for axis in (1, 0):
        big = np.max(np.abs(M), axis=axis)
        f = np.where(big > 0, np.exp2(-np.round(np.log2(np.where(big > 0, big, 1.0)))), 1.0)
        M = M * (f[:, None] if axis == 1 else f[None, :])
    return M


def _symbolic_stability(A: sp.Matrix, params) -> str:
    """Decide from the signs SymPy can prove under the parameters' assumptions.

    First the eigenvalues' real parts; failing that, the characteristic polynomial
    p(s) = s^k q(s) with q(0) != 0: a negative coefficient means unstable (a polynomial
    whose roots all have Re <= 0 has no negative coefficient); positive coefficients and
    Hurwitz determinants of q put its roots in the open left half-plane, so the model is
    stable for k = 0, marginal when the k zero eigenvalues are semisimple (k = 1, or
    n - rank A = k: a DC motor's free shaft angle) and unstable otherwise (a free mass
    drifts). Beyond four states the symbolic characteristic polynomial is too costly.
    """
    names = ", ".join(p.name for p in params)
    if A.rows > 4:
        raise ParameterError(
            f"stability with symbolic parameters ({names}) is decided for up to 4 states; "
            f"this model has {A.rows}: call .subs({{...}}) with numeric values first"
        )
    try:
        eig = A.eigenvals() if A.rows <= 4 else {}
    except Exception:  # noqa: BLE001 - eigenvals may fail on large symbolic matrices
        eig = {}
    verdict = _eigenvalue_signs(eig) or _characteristic_signs(A) or _axis_structure(A, eig)
    if verdict is not None:
        return verdict
    raise ParameterError(
        f"stability cannot be decided for every value of {names}: the signs of the "
        "eigenvalues' real parts depend on them. Call .subs({...}) with numeric values"
    )


def _eigenvalue_signs(eig: dict) -> str | None:
    """'unstable' when a real part is provably positive, 'stable' when all are provably
    negative, else None (undecided)."""
    signs = [sp.re(sp.simplify(lam)).is_positive for lam in eig] if eig else []
    if any(sg is True for sg in signs):
        return "unstable"
    negs = [sp.re(sp.simplify(lam)).is_negative for lam in eig]
    if eig and all(sg is True for sg in negs):
        return "stable"
    return None


def _characteristic_signs(A: sp.Matrix) -> str | None:
    """The verdict from the characteristic polynomial p(s) = s^k q(s) (see
    :func:`_symbolic_stability`), or None when its signs are not all proven."""
    poly = (A.charpoly(laplace_s)).all_coeffs()
    coeffs = [sp.simplify(c / poly[0]) for c in poly]
    if any(c.is_negative for c in coeffs):
        return "unstable"
    k = 0
    while len(coeffs) > 1 and coeffs[-1].is_zero:
        coeffs.pop()
        k += 1
    if all(c.is_positive for c in coeffs) and _hurwitz_positive(coeffs):
        if k == 0:
            return "stable"
        if k == 1 or A.rows - A.rank(simplify=True) == k:
            return "marginal"
        return "unstable"
    return None


def _axis_structure(A: sp.Matrix, eig: dict) -> str | None:
    """When every eigenvalue not provably in the left half-plane is provably on the axis:
    'unstable' if one of them has a Jordan block, else 'marginal'; None otherwise."""
    if eig and all(sp.re(lam).is_zero for lam in eig if not sp.re(lam).is_negative):
        # On-axis eigenvalues known exactly: check their Jordan structure.
        n = A.rows
        for lam, mult in eig.items():
            if sp.re(lam).is_zero and n - (A - lam * sp.eye(n)).rank(simplify=True) < mult:
                return "unstable"
        return "marginal"
    return None


def _hurwitz_positive(coeffs) -> bool:
    """All leading principal minors of the Hurwitz matrix provably positive."""
    n = len(coeffs) - 1
    a = coeffs
    H = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            k = 2 * j - i + 1
            H[i, j] = a[k] if 0 <= k <= n else 0
    for k in range(1, n + 1):
        if sp.simplify(H[:k, :k].det()).is_positive is not True:
            return False
    return True


# -- exact stability ------------------------------------------------------------------------
def _exact_field(A: sp.Matrix):
    """(DomainMatrix of A, its field) when every entry of A is an exact real algebraic
    number (an integer, a rational, sqrt(2), ...), else None (floats, pi, complex)."""
    entries = list(A)
    if any(e.has(sp.Float) or e.is_extended_real is not True for e in entries):
        return None
    from sympy.polys.constructor import construct_domain
    try:
        K, elems = construct_domain(entries, extension=True)
    except Exception:  # noqa: BLE001 - not an algebraic number field: the numeric rule decides
        return None
    if not (K.is_ZZ or K.is_QQ or K.is_AlgebraicField):
        return None
    K = K.get_field()
    n = A.rows
    rows = [[K.convert(elems[i * n + j]) for j in range(n)] for i in range(n)]
    return DomainMatrix(rows, (n, n), K), K


def _exact_sign(K, a) -> int:
    """The sign of an element of Q or of a real number field: zero is decided exactly in the
    field; the sign of a nonzero algebraic number by evaluation at rising precision."""
    if K.is_zero(a):
        return 0
    if K.is_QQ:
        return 1 if a > 0 else -1
    expr = K.to_sympy(a)
    for digits in (30, 200, 1000):
        v = sp.N(expr, digits)
        if v != 0 and abs(v) > sp.Float(10) ** (20 - digits):
            return 1 if v > 0 else -1
    raise ModelError(f"stability: the sign of the algebraic number {expr} (nonzero) cannot be "
                     "found at 1000 digits; substitute simpler parameter values")


def _exact_stability(dm: DomainMatrix, K) -> str:
    """Stability decided exactly from the characteristic polynomial p of A over the field K.

    p = s^k q(s) with q(0) != 0; each squarefree factor g of q (multiplicity m) is split as
    g = e r with e = gcd(g(s), g(-s)): e holds exactly the roots whose mirror -lambda is a
    root too (every root on the imaginary axis, and pairs +-lambda of which one is in the
    right half-plane); r has no root on the axis, so it is Hurwitz (Routh-Hurwitz
    determinants, signs decided exactly) or has a root with Re > 0. e(s) = E(s^2) is even;
    its roots are all on the axis iff every root of E is real and negative (counted exactly
    by Sturm sequences), else a mirror pair puts one in the right half-plane. An axis root
    (or 0) is harmless only when semisimple: dim ker e(A) = deg(e) m, and dim ker A = k (a
    Jordan block means t^j e^{j w t} growth: a free mass drifts).
    """
    n = dm.shape[0]
    if n == 0:
        return "stable"
    s = laplace_s
    p = sp.Poly([K.to_sympy(c) for c in dm.charpoly()], s, domain=K)
    k = 0
    while k < n and p.coeff_monomial(s**k) == 0:
        k += 1
    q = sp.Poly(sp.quo(p.as_expr(), s**k, s), s, domain=K)
    on_axis = k > 0
    for g, m in q.sqf_list()[1]:
        g_minus = sp.Poly(g.as_expr().subs(s, -s), s, domain=K)
        e = sp.gcd(g, g_minus)
        r = sp.quo(g, e)
        if not _hurwitz(r, K):
            return "unstable"  # r has no root on the axis: one is in the right half-plane
        if e.degree() <= 0:
            continue
        E = sp.Poly(e.all_coeffs()[::2], s, domain=K)  # e(s) = E(s^2): even, as e(0) != 0
        if E.count_roots(None, 0) != E.degree():
            return "unstable"  # a root of e off the axis, so a mirror pair with Re > 0
        on_axis = True
        if m > 1 and n - _poly_at(e, dm, K).rank() != e.degree() * m:
            return "unstable"  # a Jordan block at an eigenvalue on the imaginary axis
    if k > 1 and n - dm.rank() != k:
        return "unstable"  # a Jordan block at 0: a free mass drifts
    return "marginal" if on_axis else "stable"


def _hurwitz(r: sp.Poly, K) -> bool:
    """All roots of r in the open left half-plane (Routh-Hurwitz: the leading principal
    minors of the Hurwitz matrix of the monic r are positive)."""
    d = r.degree()
    if d <= 0:
        return True
    a = [K.convert(c) for c in r.monic().all_coeffs()]  # a[0] = 1 >= ... a[d]
    if any(_exact_sign(K, c) <= 0 for c in a):
        return False
    H = [[a[2 * j - i + 1] if 0 <= 2 * j - i + 1 <= d else K.zero for j in range(d)]
         for i in range(d)]
    for size in range(1, d + 1):
        minor = DomainMatrix([row[:size] for row in H[:size]], (size, size), K).det()
        if _exact_sign(K, minor) <= 0:
            return False
    return True


def _poly_at(e: sp.Poly, dm: DomainMatrix, K) -> DomainMatrix:
    """e(A) by Horner's rule, exactly over K."""
    n = dm.shape[0]
    eye = DomainMatrix.eye(n, K)
    out = DomainMatrix.zeros((n, n), K)
    for c in e.all_coeffs():
        out = out * dm + eye * K.convert(c)
    return out

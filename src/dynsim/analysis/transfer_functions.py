"""The algebra of transfer functions G(s) = C (sI - A)^{-1} B + D, exact over Q.

The numerators and the characteristic polynomial by the Faddeev-LeVerrier recursion from
the exact binary values of float entries, common factors cancelled by the gcd over Q, then
rounded back to floats (monic denominator); near pole-zero pairs cancelled only within a
given tolerance; the exact solve of (sI - A) X = B for symbolic and exact models; the
normal form (factored, or monic denominator) of each entry. See
:meth:`dynsim.analysis.linear.LinearModel.transfer_function`.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy import QQ
from sympy.polys.matrices import DomainMatrix

from ..core.symbols import s as laplace_s


def _normal_form(e: sp.Expr) -> sp.Expr:
    """A ratio of polynomials in s: factored when exact, monic denominator when numeric."""
    e = sp.cancel(sp.together(e))
    if not e.has(sp.Float):
        return sp.factor(e)
    num, den = sp.fraction(e)
    den_p = sp.Poly(den, laplace_s)
    lc = den_p.LC()
    one = {sp.Float(1.0): sp.S.One}
    num_e = (sp.Poly(num, laplace_s).as_expr() / lc).expand().xreplace(one)
    den_e = (den_p.as_expr() / lc).expand().xreplace(one)
    return num_e / den_e


def _exact_rational(x: float):
    """The float x as the exact rational it is (its binary value, not a nearby decimal)."""
    return QQ(*(int(k) for k in float(x).as_integer_ratio()))


def _adjugate_transfer(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray):
    """Numerator polynomials N_ij(s) = (C adj(sI - A) B + D p(s))_ij and p(s) = det(sI - A),
    exactly over Q from the exact binary values of the floats A, B, C, D; coefficient lists,
    highest power first (p monic of degree n).

    The adjugate by the Faddeev-LeVerrier recursion: with p(s) = s^n + c_{n-1} s^{n-1} + ...
    + c_0, adj(sI - A) = sum_k M_k s^k, M_{n-1} = I, M_{k-1} = A M_k + c_k I (compare the
    powers of s in (sI - A) adj(sI - A) = p(s) I); here applied to B, so N_k = M_k B."""
    n = A.shape[0]

    def dm(M):
        return DomainMatrix([[_exact_rational(v) for v in row] for row in M], M.shape, QQ)

    Aq, Bq, Cq, Dq = dm(A), dm(B), dm(C), dm(D)
    p = Aq.charpoly() if n else [QQ(1)]          # [1, c_{n-1}, ..., c_0]
    coeffs = [None] * n                          # coeffs[k] = C M_k B
    Nk = Bq
    for k in range(n - 1, -1, -1):
        coeffs[k] = (Cq * Nk).to_list()
        if k:
            Nk = Aq * Nk + Bq * p[n - k]          # M_{k-1} B = A M_k B + c_k B
    nums = []
    for i in range(C.shape[0]):
        row = []
        for j in range(B.shape[1]):
            # highest power first: s^n from D p(s) only, then s^k, k = n-1..0
            num = [Dq[i, j].element * p[0]]
            num += [coeffs[k][i][j] + Dq[i, j].element * p[n - k] for k in range(n - 1, -1, -1)]
            row.append(num)
        nums.append(row)
    return nums, p


def _cancelled(num: list, den: list) -> tuple[sp.Poly, sp.Poly]:
    """num/den with their exact common factor (gcd over Q) cancelled; den monic."""
    N = sp.Poly(num, laplace_s, domain=QQ)
    P = sp.Poly(den, laplace_s, domain=QQ)
    if N.is_zero:
        return N, sp.Poly(1, laplace_s, domain=QQ)
    g = sp.gcd(N, P)
    N, P = sp.quo(N, g), sp.quo(P, g)
    lc = P.LC()
    return N.quo_ground(lc), P.quo_ground(lc)


def _float_ratio(N: sp.Poly, P: sp.Poly, tol: float | None = None) -> sp.Expr:
    """N(s)/P(s) with the exact rational coefficients rounded to floats; a coefficient of 1
    (the monic denominator's leading one) printed as 1, zero coefficients dropped. With
    ``tol``, pole-zero pairs closer than tol (relative) cancel first (see transfer_function).
    """
    def expr(coeffs):  # highest power first
        out = sp.S.Zero
        for k, c in enumerate(reversed(coeffs)):
            if c != 0:
                out += (sp.S.One if c == 1 else sp.Float(float(c))) * laplace_s**k
        return out
    num, den = N.all_coeffs(), P.all_coeffs()
    if tol is not None and not N.is_zero:
        num, den = _near_cancelled([float(c) for c in num], [float(c) for c in den], tol)
    return expr(num) / expr(den)


def _near_cancelled(num: list, den: list, tol: float) -> tuple[list, list]:
    """Cancel each pole p with the nearest remaining zero z when |p - z| <= tol max(1, |p|),
    closest pairs first (a conjugate pair's partner is equally close, so both go);
    den monic, num's leading coefficient kept."""
    zeros = list(np.roots(num)) if len(num) > 1 else []
    poles = list(np.roots(den)) if len(den) > 1 else []
    pairs = sorted((abs(p - z) / max(1.0, abs(p)), i, j)
                   for i, p in enumerate(poles) for j, z in enumerate(zeros))
    gone_p, gone_z = set(), set()
    for d, i, j in pairs:
        if d > tol:
            break
        if i not in gone_p and j not in gone_z:
            gone_p.add(i)
            gone_z.add(j)
    if not gone_p:
        return num, den

    def rebuilt(roots, gone, lead):
        kept = [r for k, r in enumerate(roots) if k not in gone]
        c = lead * np.poly(kept) if kept else np.array([lead])
        # the kept roots are closed under conjugation, so the imaginary parts are rounding
        return [float(v) for v in np.real(c)]
    return rebuilt(zeros, gone_z, num[0]), rebuilt(poles, gone_p, 1.0)


def _exact_solve(A: sp.Matrix, B: sp.Matrix) -> sp.Matrix:
    both = sp.Matrix.hstack(A, B)
    try:
        dm = DomainMatrix.from_Matrix(both).to_field()
        return dm[:, : A.rows].lu_solve(dm[:, A.rows:]).to_Matrix()
    except Exception:  # noqa: BLE001 - domain construction fails on exotic entries
        return A.LUsolve(B)

"""LinearModel: dx' = A dx + B du, dy = C dx + D du, and what is read off it.

Stability from the eigenvalues of A: stable when every real part is negative; unstable when
one is positive, or when an eigenvalue on the imaginary axis has a Jordan block (geometric
multiplicity below algebraic: a free mass drifts, x = x0 + v0 t); marginal otherwise.
Modes: for eigenvalue lambda, natural frequency w_n = |lambda|, damping ratio
zeta = -Re(lambda)/|lambda|, time constant tau = -1/Re(lambda) (negative for a growing
mode, infinite on the axis). Transfer functions G(s) = C (sI - A)^{-1} B + D, solved exactly.
Reference: Ogata, Modern Control Engineering, ch. 9; Franklin, Powell & Emami-Naeini, ch. 7.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..errors import ModelError, ParameterError
from ..model import key_name
from ..printing import Printable, latex, text
from ..symbols import s as laplace_s


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of A with its natural frequency (rad/s), damping ratio and time constant."""

    eigenvalue: complex
    natural_frequency: float
    damping_ratio: float
    time_constant: float

    def __str__(self) -> str:
        lam = self.eigenvalue
        return (f"lambda = {lam.real:+.6g}{lam.imag:+.6g}j   w_n = {self.natural_frequency:.6g} "
                f"rad/s   zeta = {self.damping_ratio:.6g}   tau = {self.time_constant:.6g} s")


@dataclass(frozen=True, repr=False)
class LinearModel(Printable):
    """A linear model in deviation variables about (x0, u0, y0); A, B, C, D are SymPy matrices.

    ``f0`` is the constant term of an affine model (linearized away from equilibrium), else None.
    """

    A: sp.Matrix
    B: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    state_names: tuple
    input_names: tuple
    output_names: tuple
    x0: dict
    u0: dict
    y0: dict
    f0: sp.Matrix | None = None

    # -- parameters -----------------------------------------------------------------------
    @property
    def parameters(self) -> list[sp.Symbol]:
        syms = set()
        for Mx in (self.A, self.B, self.C, self.D):
            syms |= Mx.free_symbols
        return sorted(syms, key=lambda x: x.name)

    @property
    def is_numeric(self) -> bool:
        return not self.parameters

    def subs(self, params: Mapping) -> LinearModel:
        """The same model with parameter values substituted (keys: symbols or names)."""
        known = {p.name: p for p in self.parameters}
        vals = {}
        for key, v in dict(params).items():
            name = key if isinstance(key, str) else (key.name if hasattr(key, "name") else str(key))
            if name not in known:
                raise ParameterError(
                    f"params gives a value for {name!r}, which is not a parameter of this "
                    f"linear model; its parameters are {', '.join(sorted(known)) or 'none'}"
                )
            vals[known[name]] = sp.sympify(v)

        def sub(Mx):
            return None if Mx is None else Mx.subs(vals)

        return replace(self, A=sub(self.A), B=sub(self.B), C=sub(self.C), D=sub(self.D),
                       y0={k: sp.sympify(v).subs(vals) for k, v in self.y0.items()},
                       f0=sub(self.f0))

    def _require_numeric(self, what: str) -> None:
        if not self.is_numeric:
            names = ", ".join(p.name for p in self.parameters)
            raise ParameterError(
                f"{what} needs numeric values for parameter(s) {names}: call "
                ".subs({...}) first or pass params= to linearize"
            )

    def _numeric(self, Mx: sp.Matrix) -> np.ndarray:
        return np.array(Mx.evalf(), dtype=float).reshape(Mx.shape)

    # -- eigen-analysis ---------------------------------------------------------------
    def eigenvalues(self):
        """Eigenvalues of A: a NumPy array when numeric, a list of SymPy roots when symbolic."""
        if self.is_numeric:
            w = np.linalg.eigvals(self._numeric(self.A)) if self.A.rows else np.array([])
            return w[np.lexsort((w.imag, w.real))]
        if self.A.rows > 4:
            self._require_numeric(f"eigenvalues() of {self.A.rows} states")
        out = []
        for lam, mult in self.A.eigenvals().items():
            out += [lam] * mult
        return out

    def stability(self) -> str:
        """'stable', 'marginal' or 'unstable' (see the module docstring)."""
        if self.is_numeric:
            return _numeric_stability(self._numeric(self.A))
        return _symbolic_stability(self.A, self.parameters)

    def modes(self) -> list[Mode]:
        """Per eigenvalue: natural frequency |lambda|, damping ratio, time constant."""
        self._require_numeric("modes()")
        out = []
        for lam in self.eigenvalues():
            lam = complex(lam)
            wn = abs(lam)
            zeta = -lam.real / wn if wn > 0 else float("nan")
            tau = -1.0 / lam.real if lam.real != 0 else float("inf")
            out.append(Mode(lam, wn, zeta, tau))
        return out

    # -- transfer functions ---------------------------------------------------------------
    def transfer_function(self, input=None, output=None):
        """G(s) = C (sI - A)^{-1} B + D in ``ds.s``; one entry when input and output are
        given (by name or symbol), or when the model is SISO; else the matrix."""
        n = self.A.rows
        sI_A = laplace_s * sp.eye(n) - self.A
        X = _exact_solve(sI_A, self.B) if n else sp.zeros(0, self.B.cols)
        G = self.C * X + self.D
        cols = range(G.cols) if input is None else [_index(self.input_names, input, "input")]
        rows = range(G.rows) if output is None else [_index(self.output_names, output, "output")]
        G = G.extract(list(rows), list(cols)).applyfunc(_normal_form)
        return G[0, 0] if G.shape == (1, 1) else G

    def frequency_response(self, omega, input=None, output=None) -> np.ndarray:
        """G(j omega) at the angular frequencies ``omega`` (rad/s), by a numeric solve of
        (j omega I - A) X = B per frequency: complex, shape (len(omega),) for one input and
        output (or a SISO model), else (len(omega), outputs, inputs). Magnitude
        ``abs(G)``, phase ``np.angle(G)``."""
        self._require_numeric("frequency_response()")
        A, B, C, D = (self._numeric(M) for M in (self.A, self.B, self.C, self.D))
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        n = A.shape[0]
        G = np.array([C @ np.linalg.solve(1j * wk * np.eye(n) - A, B) + D for wk in w])
        if input is not None:
            G = G[:, :, [_index(self.input_names, input, "input")]]
        if output is not None:
            G = G[:, [_index(self.output_names, output, "output")], :]
        return G[:, 0, 0] if G.shape[1:] == (1, 1) else G

    def to_control(self):
        """A python-control StateSpace with the same matrices and signal names."""
        self._require_numeric("to_control()")
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError(
                "to_control() needs python-control: pip install 'dynsim[control]'"
            ) from exc
        return control.ss(self._numeric(self.A), self._numeric(self.B), self._numeric(self.C),
                          self._numeric(self.D), states=list(self.state_names),
                          inputs=list(self.input_names), outputs=list(self.output_names))

    # -- presentation ---------------------------------------------------------------------
    def __str__(self) -> str:
        parts = [
            "states x = (" + ", ".join(self.state_names) + ")  inputs u = ("
            + ", ".join(self.input_names) + ")",
            "about x0 = " + ", ".join(f"{k}={text(v)}" for k, v in self.x0.items())
            + ("; u0 = " + ", ".join(f"{k}={text(v)}" for k, v in self.u0.items())
               if self.u0 else ""),
        ]
        for name in ("A", "B", "C", "D"):
            parts.append(f"{name} =\n{text(getattr(self, name))}")
        if self.f0 is not None:
            parts.append(f"f0 =\n{text(self.f0)}")
        return "\n".join(parts)

    def _repr_latex_(self) -> str:
        return (r"$A = " + latex(self.A) + r",\; B = " + latex(self.B) + r",\; C = "
                + latex(self.C) + r",\; D = " + latex(self.D) + "$")


def _index(names, key, what) -> int:
    name = key if isinstance(key, str) else _name_of(key)
    if name in names:
        return names.index(name)
    raise ModelError(f"{name!r} is not an {what} of this model; its {what}s are {', '.join(names)}")


def _name_of(key) -> str:
    return key_name(key)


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


def _exact_solve(A: sp.Matrix, B: sp.Matrix) -> sp.Matrix:
    both = sp.Matrix.hstack(A, B)
    try:
        dm = DomainMatrix.from_Matrix(both).to_field()
        return dm[:, : A.rows].lu_solve(dm[:, A.rows:]).to_Matrix()
    except Exception:  # noqa: BLE001 - domain construction fails on exotic entries
        return A.LUsolve(B)


def _numeric_stability(A: np.ndarray) -> str:
    n = A.shape[0]
    if n == 0:
        return "stable"
    w = np.linalg.eigvals(A)
    scale = max(1.0, np.linalg.norm(A, ord=np.inf))
    tol = 1e-9 * scale
    if np.any(w.real > tol):
        return "unstable"
    if np.all(w.real < -tol):
        return "stable"
    # Eigenvalues on the imaginary axis: marginal unless one has a Jordan block.
    on_axis = w[np.abs(w.real) <= tol]
    seen: list[complex] = []
    for lam in on_axis:
        if any(abs(lam - s) <= 1e-6 * scale for s in seen):
            continue
        seen.append(lam)
        alg = int(np.sum(np.abs(w - lam) <= 1e-6 * scale))
        sv = np.linalg.svd(A - lam * np.eye(n), compute_uv=False)
        rank = int(np.sum(sv > 1e-8 * scale))
        if n - rank < alg:
            return "unstable"
    return "marginal"


def _symbolic_stability(A: sp.Matrix, params) -> str:
    """Decide from the signs SymPy can prove under the parameters' assumptions.

    First the eigenvalues' real parts; failing that, the characteristic polynomial: a
    negative coefficient means unstable, and all positive Hurwitz determinants mean stable.
    Beyond four states the symbolic characteristic polynomial is too costly to be worth it.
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
    signs = [sp.re(sp.simplify(lam)).is_positive for lam in eig] if eig else []
    if any(sg is True for sg in signs):
        return "unstable"
    negs = [sp.re(sp.simplify(lam)).is_negative for lam in eig]
    if eig and all(sg is True for sg in negs):
        return "stable"
    poly = (A.charpoly(laplace_s)).all_coeffs()
    coeffs = [sp.simplify(c / poly[0]) for c in poly]
    if any(c.is_negative for c in coeffs):
        return "unstable"
    if all(c.is_positive for c in coeffs) and _hurwitz_positive(coeffs):
        return "stable"
    if eig and all(sp.re(lam).is_zero for lam in eig if not sp.re(lam).is_negative):
        # On-axis eigenvalues known exactly: check their Jordan structure.
        n = A.rows
        for lam, mult in eig.items():
            if sp.re(lam).is_zero and n - (A - lam * sp.eye(n)).rank(simplify=True) < mult:
                return "unstable"
        return "marginal"
    raise ParameterError(
        f"stability cannot be decided for every value of {names}: the signs of the "
        "eigenvalues' real parts depend on them. Call .subs({...}) with numeric values"
    )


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

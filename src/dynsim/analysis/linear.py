"""LinearModel: dx' = A dx + B du, dy = C dx + D du, and what is read off it.

Stability from the eigenvalues of A: stable when every real part is negative; unstable when
one is positive, or when an eigenvalue on the imaginary axis has a Jordan block (geometric
multiplicity below algebraic: a free mass drifts, x = x0 + v0 t); marginal otherwise.
Exact entries (rationals, algebraic numbers) are decided exactly from the characteristic
polynomial; floating-point entries by eigenvalues with rounding tolerances (see
``_numeric_stability`` for what that can miss); symbolic ones by the signs SymPy proves.
Modes: for eigenvalue lambda, natural frequency w_n = |lambda|, damping ratio
zeta = -Re(lambda)/|lambda|, time constant tau = -1/Re(lambda) (negative for a growing
mode, infinite on the axis). Transfer functions G(s) = C (sI - A)^{-1} B + D, solved exactly
(floats read as the exact binary rationals they are; see ``transfer_function``).
Reference: Ogata, Modern Control Engineering, ch. 9; Franklin, Powell & Emami-Naeini, ch. 7.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sps
import sympy as sp

from ..contract.model import check_finite, check_parameter_value, key_name
from ..core.errors import ModelError, ParameterError
from ..core.printing import Printable, html_table, latex, latex_name, text
from ..core.symbols import s as laplace_s
from .stability import (
    EXACT_STABILITY_STATES,
    _exact_field,
    _exact_stability,
    _numeric_stability,
    _symbolic_stability,
)
from .transfer_functions import (
    _adjugate_transfer,
    _cancelled,
    _exact_solve,
    _float_ratio,
    _normal_form,
)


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


class Modes(list):
    """The modes of a linear model: a list of :class:`Mode`, shown as a table."""

    def __str__(self) -> str:
        return "\n".join(str(m) for m in self)

    def _rows(self):
        for m in self:
            lam = m.eigenvalue
            yield (f"{lam.real:+.6g}{lam.imag:+.6g}j", f"{m.natural_frequency:.6g}",
                   f"{m.damping_ratio:.6g}", f"{m.time_constant:.6g}")

    def _repr_html_(self) -> str:
        return html_table(["eigenvalue", "w_n (rad/s)", "zeta", "tau (s)"], self._rows())


@dataclass(frozen=True, repr=False)
class LinearModel(Printable):
    """A linear model in deviation variables about (x0, u0, y0); A, B, C, D are SymPy matrices.

    ``f0`` is the constant term of an affine model (linearized away from equilibrium), else None.
    ``source_parameters`` holds every parameter (symbol) of the model it was linearized
    from, so that :meth:`subs` accepts one that cancelled out of A, B, C and D and checks
    its value against its assumptions.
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
    source_parameters: tuple = ()
    # (A, B, C, D) as read-only float arrays when linearize computed them in numbers: the
    # analyses use them rather than converting the SymPy matrices back (8 s at 2000 states)
    numeric_arrays: tuple | None = field(default=None, repr=False, compare=False)

    # -- parameters -----------------------------------------------------------------------
    @property
    def parameters(self) -> list[sp.Symbol]:
        if self.numeric_arrays is not None:
            return []
        syms = set()
        for Mx in (self.A, self.B, self.C, self.D):
            syms |= Mx.free_symbols
        return sorted(syms, key=lambda x: x.name)

    @property
    def is_numeric(self) -> bool:
        return not self.parameters

    def _all_symbols(self) -> dict[str, sp.Symbol]:
        """Every symbol of the model: in A-D, the operating point (x0, u0, y0) and f0."""
        syms = set(self.parameters)
        for Mx in (self.f0,):
            if Mx is not None:
                syms |= Mx.free_symbols
        for d in (self.x0, self.u0, self.y0):
            for v in d.values():
                syms |= getattr(sp.sympify(v), "free_symbols", set())
        return {x.name: x for x in syms if isinstance(x, sp.Symbol)}

    def subs(self, params: Mapping) -> LinearModel:
        """The same model with parameter values substituted (keys: symbols or names).

        Accepted are the parameters of A, B, C, D, those that appear only in the operating
        point or f0, and those of the source model that cancelled out (they change nothing).
        A value must fit the parameter's declared assumptions, as in ``simulate`` (see
        :func:`dynsim.contract.model.check_parameter_value`): M = -1 for a positive M is refused,
        since SymPy may already have simplified sqrt(M**2) to M."""
        known = self._all_symbols()
        for p in self.source_parameters:  # symbols (with their assumptions), or names
            if isinstance(p, sp.Symbol):
                known.setdefault(p.name, p)
            else:
                known.setdefault(str(p), sp.Symbol(str(p)))
        vals = {}
        for key, v in dict(params).items():
            name = key_name(key)
            if name not in known:
                raise ParameterError(
                    f"params gives a value for {name!r}, which is not a parameter of this "
                    f"linear model; its parameters are {', '.join(sorted(known)) or 'none'}"
                )
            check_parameter_value(known[name], name, v)
            check_finite(name, v)
            vals[known[name]] = sp.sympify(v)

        def sub(Mx):
            return None if Mx is None else Mx.subs(vals)

        def point(d):
            return {k: sp.sympify(v).subs(vals) for k, v in d.items()}

        return replace(self, A=sub(self.A), B=sub(self.B), C=sub(self.C), D=sub(self.D),
                       x0=point(self.x0), u0=point(self.u0), y0=point(self.y0),
                       f0=sub(self.f0), numeric_arrays=self.numeric_arrays)

    def arrays(self, sparse: bool = False) -> tuple:
        """(A, B, C, D) in numbers: NumPy arrays, or scipy.sparse CSR matrices with
        ``sparse`` (a large model's A is mostly zeros). A symbolic model needs .subs first."""
        self._require_numeric("arrays()")
        out = tuple(self._numeric(getattr(self, k), k) for k in "ABCD")
        if sparse:
            return tuple(sps.csr_matrix(M) for M in out)
        return tuple(np.array(M) for M in out)

    def _require_numeric(self, what: str) -> None:
        if not self.is_numeric:
            names = ", ".join(p.name for p in self.parameters)
            raise ParameterError(
                f"{what} needs numeric values for parameter(s) {names}: call "
                ".subs({...}) first or pass params= to linearize"
            )

    def _numeric(self, Mx: sp.Matrix, name: str = "A") -> np.ndarray:
        """A matrix as floats; NaN or infinite entries (from a parameter value such as
        nan or oo) are an error naming the entry, since every analysis would return NaN."""
        if self.numeric_arrays is not None and name in "ABCD" and len(name) == 1 \
                and Mx is getattr(self, name):
            return self.numeric_arrays["ABCD".index(name)]
        try:
            out = np.array(Mx.evalf(), dtype=complex).reshape(Mx.shape)
        except (TypeError, ValueError) as exc:
            raise ModelError(f"{name} does not evaluate to numbers: {exc}") from exc
        bad = np.argwhere(~np.isfinite(out))
        if bad.size:
            i, j = (int(k) for k in bad[0])
            raise ModelError(
                f"{name}[{i}, {j}] = {Mx[i, j]} is not finite ({len(bad)} such entr"
                f"{'y' if len(bad) == 1 else 'ies'} in {name}): a parameter value is NaN or "
                "infinite, or the operating point is singular; linearize with finite values"
            )
        if np.any(np.abs(out.imag) > 1e-12 * (1 + np.abs(out.real))):
            raise ModelError(f"{name} has complex entries: check the parameter values")
        return out.real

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
        """'stable', 'marginal' or 'unstable' (see the module docstring).

        With exact entries (integers, rationals, algebraic numbers such as sqrt(2)) and up
        to :data:`EXACT_STABILITY_STATES` states the answer is exact (see
        :func:`_exact_stability`): no rounding decides a sign, and a value that would
        underflow a double (1e-400) keeps its sign. With floating-point entries, or larger
        models, the floating-point rule of :func:`_numeric_stability` decides.
        """
        if self.is_numeric:
            exact = _exact_field(self.A) if self.A.rows <= EXACT_STABILITY_STATES else None
            if exact is not None:
                return _exact_stability(*exact)
            return _numeric_stability(self._numeric(self.A))
        return _symbolic_stability(self.A, self.parameters)

    def modes(self) -> Modes:
        """Per eigenvalue: natural frequency |lambda|, damping ratio, time constant (a list
        that prints, and shows in a notebook, as a table)."""
        self._require_numeric("modes()")
        out = Modes()
        for lam in self.eigenvalues():
            lam = complex(lam)
            wn = abs(lam)
            zeta = -lam.real / wn if wn > 0 else float("nan")
            tau = -1.0 / lam.real if lam.real != 0 else float("inf")
            out.append(Mode(lam, wn, zeta, tau))
        return out

    # -- transfer functions ---------------------------------------------------------------
    def transfer_function(self, input=None, output=None, tol=None):
        """G(s) = C (sI - A)^{-1} B + D in ``ds.s``; one entry when input and output are
        given (by name or symbol), or when the model is SISO; else the matrix.

        Symbolic or exact models: solved exactly and factored. Models with floating-point
        entries: G(s) = (C adj(sI - A) B + D p(s)) / p(s), p(s) = det(sI - A), computed
        with every float read as the exact binary rational it is (so the polynomial
        arithmetic is exact), the exact common factors of numerator and denominator
        cancelled (gcd over Q), then the coefficients rounded back to floats, with a monic
        denominator. The denominator therefore has degree <= n (n states) and its roots are
        eigenvalues of A. A near-cancellation that is not exact (a pole and a zero 1e-12
        apart because of float rounding in the model's entries) is not cancelled: it is a
        pole-zero pair of the model as given; judge it by its distance, not its presence.

        ``tol`` (numeric models only; default None: exact cancellation only) also cancels,
        after the exact reduction, each pole p and zero z with |p - z| <= tol * max(1, |p|)
        (nearest pairs first), and rebuilds the polynomials from the remaining roots with
        the numerator's leading coefficient kept: a tolerance-based minimal form, like
        python-control's ``minreal``, whose coefficients are then accurate only to about
        the rounding of the roots.
        """
        n = self.A.rows
        if tol is not None:
            ok = isinstance(tol, int | float | np.integer | np.floating) and \
                not isinstance(tol, bool)
            if not ok or not (np.isfinite(tol) and tol > 0):
                raise ModelError(f"transfer_function: tol = {tol!r} is not a positive finite "
                                 "number (the relative distance below which a pole and a "
                                 "zero cancel); give e.g. tol=1e-8, or None for exact "
                                 "cancellation only")
            self._require_numeric("transfer_function(tol=...)")
            return self._float_transfer(input, output, float(tol))
        if self.is_numeric and any(M.has(sp.Float) for M in (self.A, self.B, self.C, self.D)):
            return self._float_transfer(input, output)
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
        ``abs(G)``, phase ``np.angle(G)``. Where j omega is an eigenvalue of A the solve is
        singular; G(j omega) is then the value of the cancelled rational G(s) (a mode that
        the input does not drive or the output does not see cancels: a DC motor's free
        shaft angle leaves its speed's DC gain finite), and an error only when the pole
        remains in the entry."""
        self._require_numeric("frequency_response()")
        A, B, C, D = (self._numeric(M, k) for M, k in
                      ((self.A, "A"), (self.B, "B"), (self.C, "C"), (self.D, "D")))
        try:
            w = np.atleast_1d(np.asarray(omega, dtype=float))
        except (TypeError, ValueError) as exc:
            raise ModelError(f"frequency_response: omega = {omega!r} is not an array of "
                             "numbers (angular frequencies in rad/s)") from exc
        if not np.all(np.isfinite(w)):
            raise ModelError(f"frequency_response: omega holds {w[~np.isfinite(w)][0]}; give "
                             "finite angular frequencies (rad/s)")
        n = A.shape[0]
        cols = list(range(B.shape[1])) if input is None else \
            [_index(self.input_names, input, "input")]
        rows = list(range(C.shape[0])) if output is None else \
            [_index(self.output_names, output, "output")]
        B, C, D = B[:, cols], C[rows, :], D[np.ix_(rows, cols)]
        G = []
        exact = None
        for wk in w:
            try:
                G.append(C @ np.linalg.solve(1j * wk * np.eye(n) - A, B) + D)
            except np.linalg.LinAlgError:
                # j*wk is an eigenvalue of A; G(j wk) is still finite when that mode is
                # not both controllable from these inputs and observable at these outputs
                # (a DC motor's free shaft angle at omega = 0): the cancelled G(s) decides
                if exact is None:
                    exact = self._exact_transfer(rows, cols)
                G.append(_rational_at(exact, wk, self, rows, cols))
        G = np.array(G).reshape(len(w), len(rows), len(cols))
        return G[:, 0, 0] if G.shape[1:] == (1, 1) else G

    def _float_transfer(self, input, output, tol=None):
        """transfer_function for a model with float entries (see its docstring)."""
        A, B, C, D = (self._numeric(M, k) for M, k in
                      ((self.A, "A"), (self.B, "B"), (self.C, "C"), (self.D, "D")))
        cols = range(B.shape[1]) if input is None else [_index(self.input_names, input, "input")]
        rows = range(C.shape[0]) if output is None else \
            [_index(self.output_names, output, "output")]
        nums, den = _adjugate_transfer(A, B[:, list(cols)], C[list(rows), :],
                                       D[np.ix_(list(rows), list(cols))])
        G = sp.Matrix(len(rows), len(cols),
                      lambda i, j: _float_ratio(*_cancelled(nums[i][j], den), tol))
        return G[0, 0] if G.shape == (1, 1) else G

    def _exact_transfer(self, rows, cols) -> list[list[tuple]]:
        """G(s) for the chosen outputs and inputs, each entry a cancelled ratio (num, den),
        from A, B, C, D with each float read as the exact binary number it is."""
        def exact(Mx):
            return Mx.xreplace({f: sp.Rational(f) for f in Mx.atoms(sp.Float)})
        A, B = exact(self.A), exact(self.B)[:, cols]
        C, D = exact(self.C)[rows, :], exact(self.D).extract(rows, cols)
        n = A.rows
        X = _exact_solve(laplace_s * sp.eye(n) - A, B) if n else sp.zeros(0, len(cols))
        G = C * X + D
        return [[sp.fraction(sp.cancel(sp.together(G[i, j]))) for j in range(G.cols)]
                for i in range(G.rows)]

    def to_control(self):
        """A python-control StateSpace with the same matrices and signal names.

        python-control does not allow '.' in a signal name, so a network's "shaft.v" is
        named "shaft_v" there; ``sys.dynsim_labels`` maps each changed name back
        ({"shaft_v": "shaft.v"})."""
        self._require_numeric("to_control()")
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError(
                "to_control() needs python-control: pip install 'dynsim[control]'"
            ) from exc
        labels: dict[str, str] = {}

        def names(originals):
            # python-control refuses '.' in signal names (it is its own separator): a
            # network's "shaft.v" becomes "shaft_v"; the original is kept in dynsim_labels
            out = []
            for name in originals:
                new = str(name).replace(".", "_")
                while new in labels and labels[new] != name:
                    new += "_"
                labels[new] = name
                out.append(new)
            return out

        sys = control.ss(self._numeric(self.A, "A"), self._numeric(self.B, "B"),
                         self._numeric(self.C, "C"), self._numeric(self.D, "D"),
                         states=names(self.state_names), inputs=names(self.input_names),
                         outputs=names(self.output_names))
        sys.dynsim_labels = {k: v for k, v in labels.items() if k != v}
        return sys

    # -- control analysis, delegated to python-control ------------------------------------
    def _siso(self, input=None, output=None, what: str = "this analysis"):
        """The python-control system from ``input`` to ``output`` (names or indices; the
        only one when the model is SISO)."""
        sys = self.to_control()
        if input is None and len(self.input_names) != 1:
            raise ModelError(f"{what} is of one input to one output: name the input "
                             f"(one of {', '.join(self.input_names) or 'none'})")
        if output is None and len(self.output_names) != 1:
            raise ModelError(f"{what} is of one input to one output: name the output "
                             f"(one of {', '.join(self.output_names) or 'none'})")
        j = 0 if input is None else _index(self.input_names, input, "input")
        i = 0 if output is None else _index(self.output_names, output, "output")
        return sys[i, j]

    def tf(self, input=None, output=None):
        """G(s) as a ``sympy.physics.control.TransferFunction`` (one input to one output,
        by name), or a ``TransferFunctionMatrix`` of every pair when the model is MIMO and
        none is named: composable symbolically (``Series``, ``Parallel``, ``Feedback``)."""
        from sympy.physics.control import TransferFunction, TransferFunctionMatrix

        if input is not None or output is not None or (
                len(self.input_names) == 1 and len(self.output_names) == 1):
            G = self.transfer_function(input=input, output=output)
            return TransferFunction.from_rational_expression(sp.together(G), laplace_s)
        G = self.transfer_function()
        return TransferFunctionMatrix([
            [TransferFunction.from_rational_expression(sp.together(G[i, j]), laplace_s)
             for j in range(G.cols)] for i in range(G.rows)])

    def bode(self, input=None, output=None, omega=None, plot: bool = True, **kwargs):
        """The Bode diagram from ``input`` to ``output`` by python-control's
        ``bode_plot`` (``plot=False``: its ``frequency_response`` data instead)."""
        control = _control("bode()")
        sys = self._siso(input, output, "bode()")
        if not plot:
            return control.frequency_response(sys, omega)
        return control.bode_plot(sys, omega, **kwargs)

    def margins(self, input=None, output=None) -> dict:
        """Gain and phase margins of the loop transfer function from ``input`` to
        ``output`` (python-control's ``stability_margins``): gain_margin (a factor),
        phase_margin (degrees), stability_margin, and their crossover frequencies (rad/s)."""
        control = _control("margins()")
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(
            self._siso(input, output, "margins()"))
        return {"gain_margin": float(gm), "phase_margin": float(pm),
                "stability_margin": float(sm), "phase_crossover": float(wpc),
                "gain_crossover": float(wgc), "stability_margin_frequency": float(wms)}

    def step_response(self, T=None, input=None, output=None):
        """python-control's ``step_response`` (deviation variables about the operating
        point), with the model's signal names."""
        control = _control("step_response()")
        return control.step_response(self._siso(input, output, "step_response()"), T)

    def root_locus(self, input=None, output=None, gains=None, plot: bool = True, **kwargs):
        """The root locus of the loop from ``input`` to ``output`` under gain k (python-
        control's ``root_locus_plot``, or with ``plot=False`` its ``root_locus_map``)."""
        control = _control("root_locus()")
        sys = self._siso(input, output, "root_locus()")
        if not plot:
            return control.root_locus_map(sys, gains)
        return control.root_locus_plot(sys, gains, **kwargs)

    def nyquist(self, input=None, output=None, omega=None, plot: bool = True, **kwargs):
        """The Nyquist diagram (python-control's ``nyquist_plot``; ``plot=False``: its
        ``nyquist_response``, with the encirclement count)."""
        control = _control("nyquist()")
        sys = self._siso(input, output, "nyquist()")
        if not plot:
            return control.nyquist_response(sys, omega)
        return control.nyquist_plot(sys, omega, **kwargs)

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
        """The matrices with their labels: x = (states), u = (inputs), y = (outputs)."""
        def vec(names):
            return r"\left(" + ", ".join(latex_name(n) for n in names) + r"\right)"
        head = (r"x = " + vec(self.state_names) + r",\; u = " + vec(self.input_names)
                + r",\; y = " + vec(self.output_names) + r" \\ ")
        return (r"$\begin{gathered}" + head + r"A = " + latex(self.A) + r",\; B = "
                + latex(self.B) + r",\; C = " + latex(self.C) + r",\; D = "
                + latex(self.D) + r"\end{gathered}$")


def _control(what: str):
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(f"{what} needs python-control: pip install 'dynsim[control]'") \
            from exc
    return control


def _index(names, key, what) -> int:
    name = key_name(key)
    if name in names:
        return names.index(name)
    raise ModelError(f"{name!r} is not an {what} of this model; its {what}s are {', '.join(names)}")



def _rational_at(G: list[list[tuple]], wk: float, lin: LinearModel, rows, cols) -> np.ndarray:
    """The cancelled G(s) = num/den at s = j wk, exactly; an error when a pole at j wk
    remains in an entry (that mode reaches the output from the input)."""
    s_k = sp.I * sp.Rational(float(wk))
    out = np.zeros((len(rows), len(cols)), dtype=complex)
    for i, row in enumerate(G):
        for j, (num, den) in enumerate(row):
            d = sp.expand(den.subs(laplace_s, s_k))
            if d == 0:
                raise ModelError(
                    f"frequency_response: G(j omega) from input {lin.input_names[cols[j]]} to "
                    f"output {lin.output_names[rows[i]]} is infinite at omega = {wk:g} rad/s: "
                    f"j*{wk:g} is a pole of it (an eigenvalue of A whose mode this input "
                    "drives and this output sees; an undamped mode resonates there); leave "
                    "that frequency out or add damping"
                )
            out[i, j] = complex(sp.expand(num.subs(laplace_s, s_k)) / d)
    return out

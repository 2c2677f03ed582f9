"""Hamilton's equations: a system stated by its Hamiltonian H(q, p, t).

The canonical equations, with generalized forces Q_i(q, p, u, t) that H does not hold
(dissipation, inputs):

    q_i' = dH/dp_i,        p_i' = -dH/dq_i + Q_i.

The state is (q, p): coordinates and momenta, both functions of time made by
``ds.coordinates``. From a Lagrangian L = T - V the Legendre transform gives them
(:func:`legendre`): p_i = dL/dq_i', which for a kinetic energy quadratic in the velocities
is p = M(q) q' + b(q, t), so q' = M^-1 (p - b) and H = p . q' - L at that q'. The
dissipation D enters as Q_i = -dD/dq_i' at q'(q, p), and the Lagrangian's forces as they
are (Goldstein, *Classical Mechanics*, ch. 8; Lanczos, *The Variational Principles of
Mechanics*, ch. VI).

The Poisson bracket {f, g} = sum_i df/dq_i dg/dp_i - df/dp_i dg/dq_i gives the rate of any
f(q, p, t) along the motion, df/dt = {f, H} + df/dt|explicit + sum_i df/dp_i Q_i, which
:meth:`Hamiltonian.is_conserved` checks symbolically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from ..core.algebra import refuse_nonfinite
from ..core.errors import ModelError
from ..core.printing import Printable, latex, latex_name, text
from ..core.symbols import is_coordinate, t
from ..form.statespace import StateSpace


def _name(q) -> str:
    return q.func.__name__


class Hamiltonian(Printable):
    """H(q, p, t) over ``coordinates`` q and ``momenta`` p (functions of t from
    ``ds.coordinates``, one momentum per coordinate), with generalized ``forces`` Q by
    coordinate (functions of q, p, inputs and t). ``velocities`` (from a Lagrangian) maps
    each q_i' to its expression in (q, p)."""

    def __init__(self, H, coordinates: Sequence, momenta: Sequence,
                 forces: Mapping | None = None, velocities: Mapping | None = None):
        H = sp.sympify(H)
        # SymPy folds a NaN coefficient into H = nan, whose derivatives are 0: a model
        # without motion. The infinities likewise: refuse them as the Lagrangian does.
        refuse_nonfinite(H, "Hamiltonian: H")
        coordinates, momenta = list(coordinates), list(momenta)
        for what, objs in (("coordinate", coordinates), ("momentum", momenta)):
            for obj in objs:
                if not is_coordinate(obj):
                    raise ModelError(f"Hamiltonian: the {what} {obj!r} is not a function of "
                                     "time; make coordinates and momenta with "
                                     "ds.coordinates('q p_q')")
        if len(coordinates) != len(momenta) or not coordinates:
            raise ModelError(f"Hamiltonian: give one momentum per coordinate ("
                             f"{len(coordinates)} coordinates, {len(momenta)} momenta)")
        if len(set(coordinates) | set(momenta)) != 2 * len(coordinates):
            raise ModelError("Hamiltonian: a coordinate or momentum is listed twice")
        velocities_in = [d for d in H.atoms(sp.Derivative)]
        if velocities_in:
            raise ModelError(f"Hamiltonian: H holds the velocity {text(velocities_in[0])}; "
                             "H is a function of the coordinates and momenta (and t): "
                             "replace velocities by momenta (or start from ds.Lagrangian "
                             "and call .hamiltonian())")
        forces = dict(forces or {})
        for key, Q in forces.items():
            if key not in coordinates:
                raise ModelError(f"Hamiltonian: forces has a key {key!r}, which is not one "
                                 "of the coordinates: a generalized force is keyed by its "
                                 "coordinate")
            refuse_nonfinite(sp.sympify(Q), f"Hamiltonian: the force on {_name(key)}")
            if sp.sympify(Q).atoms(sp.Derivative):
                raise ModelError(f"Hamiltonian: the force on {_name(key)} holds a velocity; "
                                 "write it in the coordinates and momenta")
        self.H = H
        self.coordinates = coordinates
        self.momenta = momenta
        self.forces = {q: sp.sympify(forces.get(q, 0)) for q in coordinates}
        self.velocities = dict(velocities or {})

    # -- the canonical equations ----------------------------------------------------------
    def rates(self) -> list[sp.Expr]:
        """(q', p') = (dH/dp, -dH/dq + Q), in the order of the states (q..., p...)."""
        dq = [sp.diff(self.H, p) for p in self.momenta]
        dp = [-sp.diff(self.H, q) + self.forces[q] for q in self.coordinates]
        return dq + dp

    def equations(self) -> list[sp.Eq]:
        states = [*self.coordinates, *self.momenta]
        return [sp.Eq(x.diff(t), r) for x, r in zip(states, self.rates())]

    def state_space(self, outputs=None):
        """The canonical state space, states (q, p)."""
        return StateSpace(self.rates(), [*self.coordinates, *self.momenta], outputs=outputs)

    # -- brackets and first integrals -------------------------------------------------------
    def poisson_bracket(self, f, g) -> sp.Expr:
        """{f, g} = sum_i df/dq_i dg/dp_i - df/dp_i dg/dq_i."""
        return poisson_bracket(f, g, self.coordinates, self.momenta)

    def rate_of(self, f) -> sp.Expr:
        """df/dt along the motion: {f, H} + df/dt (explicit) + sum_i df/dp_i Q_i."""
        f = sp.sympify(f)
        explicit = _explicit_time_derivative(f, [*self.coordinates, *self.momenta])
        return (self.poisson_bracket(f, self.H) + explicit
                + sum(sp.diff(f, p) * self.forces[q]
                      for q, p in zip(self.coordinates, self.momenta)))

    def is_conserved(self, f) -> bool:
        """Whether f(q, p, t) is constant along every motion (its rate simplifies to 0)."""
        return sp.simplify(self.rate_of(f)) == 0

    # -- presentation -------------------------------------------------------------------------
    def __str__(self) -> str:
        rows = [f"H = {text(self.H)}"]
        rows += [f"Q_{_name(q)} = {text(Q)}" for q, Q in self.forces.items() if Q != 0]
        return "\n".join(rows)

    def _repr_latex_(self) -> str:
        rows = [f"H &= {latex(self.H)}"]
        rows += [r"Q_{" + latex_name(_name(q)) + "} &= " + latex(Q)
                 for q, Q in self.forces.items() if Q != 0]
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"


def poisson_bracket(f, g, coordinates: Sequence, momenta: Sequence) -> sp.Expr:
    """{f, g} = sum_i df/dq_i dg/dp_i - df/dp_i dg/dq_i over the pairs (q_i, p_i)."""
    f, g = sp.sympify(f), sp.sympify(g)
    return sp.expand(sum(sp.diff(f, q) * sp.diff(g, p) - sp.diff(f, p) * sp.diff(g, q)
                         for q, p in zip(coordinates, momenta)))


def _explicit_time_derivative(f, states) -> sp.Expr:
    """df/dt with the states held fixed."""
    X = sp.symbols(f"_hx0:{len(states)}")
    frozen = f.xreplace(dict(zip(states, X)))
    return sp.diff(frozen, t).xreplace(dict(zip(X, states)))


def legendre(T, V, D, forces: Mapping, coordinates: Sequence, momenta=None) -> Hamiltonian:
    """The Hamiltonian of L = T - V by the Legendre transform (see the module docstring).
    ``momenta``: the momenta's functions (default p_<q>). The momenta must be linear in
    the velocities (T quadratic in them, as in mechanics and circuits)."""
    coordinates = list(coordinates)
    n = len(coordinates)
    if momenta is None:
        momenta = [sp.Function(f"p_{_name(q)}", real=True)(t) for q in coordinates]
    momenta = list(momenta)
    if len(momenta) != n:
        raise ModelError(f"hamiltonian: give one momentum per coordinate ({n})")
    vel = [q.diff(t) for q in coordinates]
    Vs = sp.symbols(f"_hv0:{n}", real=True)
    Xs = sp.symbols(f"_hq0:{n}", real=True)
    Ps = sp.symbols(f"_hp0:{n}", real=True)
    to_sym = {**dict(zip(vel, Vs)), **dict(zip(coordinates, Xs))}
    L = (sp.sympify(T) - sp.sympify(V)).xreplace(to_sym)
    if L.atoms(sp.Derivative):
        raise ModelError("hamiltonian: L holds accelerations or derivatives of "
                         "non-coordinates; the Legendre transform needs L(q, q', t)")
    p_of_v = [sp.diff(L, v) for v in Vs]
    M = sp.Matrix(n, n, lambda i, j: sp.diff(p_of_v[i], Vs[j]))
    if any(M.has(v) for v in Vs):
        raise ModelError("hamiltonian: the momenta dL/dq' are not linear in the velocities "
                         "(T is not quadratic in them), so the Legendre transform has no "
                         "closed form here: state the system by its H with ds.Hamiltonian")
    b = sp.Matrix([p.xreplace(dict.fromkeys(Vs, 0)) for p in p_of_v])
    # T = v^T M v / 2 + b^T v + T0, so p = M v + b and H = p . v - L = w^T M^-1 w / 2 - T0
    # + V with w = p - b; M^-1 = adj(M) / det(M) keeps H one fraction without any
    # simplification (SymPy's simplify took minutes on a double pendulum's H)
    det = sp.trigsimp(sp.factor(M.det(method="berkowitz")))
    if det == 0:
        raise ModelError("hamiltonian: the matrix d^2 L / dq'^2 is singular: a coordinate "
                         "has no inertia, and the Legendre transform does not exist (the "
                         "Lagrangian is degenerate)")
    adj = M.adjugate(method="berkowitz")
    w = sp.Matrix(Ps) - b
    v_of_p = list(adj * w / det)
    T0 = sp.sympify(T).xreplace(to_sym).xreplace(dict.fromkeys(Vs, 0))
    H = (w.T * adj * w)[0, 0] / (2 * det) - T0 + sp.sympify(V).xreplace(to_sym)
    at = dict(zip(Vs, v_of_p))
    back = {**dict(zip(Xs, coordinates)), **dict(zip(Ps, momenta))}
    Q = {}
    for q, v in zip(coordinates, Vs):
        Qi = sp.sympify(forces.get(q, 0)) - sp.diff(sp.sympify(D).xreplace(to_sym), v)
        Q[q] = Qi.xreplace(to_sym).xreplace(at).xreplace(back)
    velocities = {dq: e.xreplace(back) for dq, e in zip(vel, v_of_p)}
    return Hamiltonian(H.xreplace(back), coordinates, momenta, Q, velocities)


__all__ = ["Hamiltonian", "poisson_bracket", "legendre"]

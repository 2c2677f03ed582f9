"""The integrators, in one table of rows of one type: the adaptive methods of the compiled
loop, the fixed-step symplectic schemes and the exact response of a linear model.

Every name, id, order and description that simulate() validates, reports or prints comes
from here, and the C side is printed from it (:mod:`dynsim.numeric.abi`: ``enum MethodId``
and ``METHODS`` from the adaptive rows, ``enum FixedScheme`` from the fixed ones).
Orders follow Hairer, Norsett & Wanner: ``order`` is that
of the solution, ``error_order`` that of the embedded error estimate (the step-size
controller's exponent is -1/(error_order + 1), and Hairer's starting-step rule uses it),
``dense_order`` that of the continuous output used for t_eval and event location.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.errors import ModelError


@dataclass(frozen=True)
class Integrator:
    """One integration method of the compiled runner."""

    name: str            # as the user writes it (case-insensitive) and stats report it
    id: int              # the C enum MethodId
    order: int
    error_order: int
    stages: int          # right-hand-side evaluations per step (Radau: Newton stages)
    dense_order: int
    implicit: bool       # handles stiff problems (Newton iteration on the Jacobian)
    description: str
    aliases: tuple[str, ...] = ()
    # the analytic Jacobian is generated and compiled for it (Radau, and auto, which may
    # hand over to Radau); the explicit methods' libraries leave it out
    uses_jacobian: bool = False
    # "adaptive": the compiled loop (dynsim_simulate, id = MethodId); "fixed": a fixed-step
    # scheme (dynsim_fixed, id = FixedScheme, run with step=); "exact": answered in Python
    kind: str = "adaptive"


AUTO = Integrator("auto", 0, 5, 4, 6, 4, False,
                  "Dormand-Prince 5(4) (DOP853 at rtol <= 1e-9) and Radau IIA, switching "
                  "both ways in the loop to "
                  "whichever advances further per unit of work (trials when Hairer's "
                  "stiffness test fires or on a doubling budget; stats['methods'])",
                  uses_jacobian=True)
RK45 = Integrator("RK45", 1, 5, 4, 6, 4, False,
                  "Dormand-Prince 5(4), explicit, 4th-order dense output", aliases=("dopri5",))
DOP853 = Integrator("DOP853", 2, 8, 7, 12, 7, False,
                    "Dormand-Prince 8(5,3), explicit, 7th-order dense output")
RADAU = Integrator("Radau", 3, 5, 3, 3, 3, True,
                   "Radau IIA order 5, implicit (simplified Newton, analytic Jacobian), "
                   "for stiff problems", uses_jacobian=True)

INTEGRATORS: tuple[Integrator, ...] = (AUTO, RK45, DOP853, RADAU)

# the fixed-step symplectic schemes (csrc/solvers.c, dynsim_fixed): no error estimate, a
# cubic Hermite continuous output; simulate() runs them with step=, apart from the loop
GAUSS4 = Integrator("gauss4", 0, 4, 0, 2, 3, True, "Gauss-Legendre collocation, 2 stages, "
                    "order 4: symplectic, symmetric", kind="fixed")
GAUSS6 = Integrator("gauss6", 1, 6, 0, 3, 3, True, "Gauss-Legendre collocation, 3 stages, "
                    "order 6: symplectic, symmetric", aliases=("symplectic",), kind="fixed")
VERLET = Integrator("verlet", 2, 2, 0, 1, 3, False, "Stormer-Verlet (leapfrog), order 2, "
                    "for separable models: q' = f(p), p' = g(q)", kind="fixed")
FIXED: tuple[Integrator, ...] = (GAUSS4, GAUSS6, VERLET)

# not an integrator of the compiled runner: simulate() answers it in Python (see
# dynsim.numeric.lti), for linear time-invariant models with piecewise-constant inputs
EXPM = Integrator("expm", -1, 0, 0, 0, 0, False, "exact response of a linear time-invariant "
                  "model to piecewise-constant inputs by the matrix exponential: no step "
                  "size, no tolerance, no compilation", kind="exact")

# (name, description) and name -> (scheme, order, description): the views simulate reads
EXACT = (EXPM.name, EXPM.description)
SYMPLECTIC = {m.name: (m.id, m.order, m.description) for m in FIXED}
SYMPLECTIC.update({a: SYMPLECTIC[m.name] for m in FIXED for a in m.aliases})
_BY_NAME = {n.lower(): m for m in INTEGRATORS for n in (m.name, *m.aliases)}
_BY_ID = {m.id: m for m in INTEGRATORS}


def names() -> list[str]:
    """The method names a user may pass, in table order."""
    return [m.name for m in INTEGRATORS]


def get(method) -> Integrator:
    """The integrator called ``method`` (case-insensitive); a clear error otherwise."""
    if isinstance(method, Integrator):
        return method
    if isinstance(method, str) and method.lower() in _BY_NAME:
        return _BY_NAME[method.lower()]
    raise ModelError(
        f"method {method!r} is not known; use one of {', '.join(names())}, {EXACT[0]}, "
        f"{', '.join(SYMPLECTIC)}:\n"
        + "\n".join(f"  {m.name}: {m.description}" for m in INTEGRATORS)
        + f"\n  {EXACT[0]}: {EXACT[1]}"
        + "".join(f"\n  {k}: {v[2]} (fixed step=)" for k, v in SYMPLECTIC.items())
    )


def by_id(code: int) -> Integrator:
    """The integrator with C id ``code``."""
    return _BY_ID[int(code)]

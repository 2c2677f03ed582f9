"""What dynsim takes from its dependencies' internals, in one place, with the releases it is
tested on.

SymEngine exposes some of its classes only through its Cython wrapper module
(``symengine.lib.symengine_wrapper``), which is not public API and changes between releases:

- ``PyFunction``: a SymPy function SymEngine cannot represent, kept as an opaque object that
  ``xreplace``, ``subs`` and ``diff`` do not enter;
- ``Constant``: pi, E, EulerGamma and the like;
- the class of an applied undefined function ``f(k)`` (``FunctionSymbol`` up to 0.15,
  ``AppliedUndef`` from 0.16 on).

pyproject.toml bounds SymEngine to the releases this module is tested with
(:data:`SYMENGINE_TESTED`); under another release the names are looked up all the same, a
missing one fails the import with a message naming SymEngine and the range (never later,
inside a derivation), and ``make test`` refuses to run (tests/conftest.py checks every
declared range against what is installed).
"""

from __future__ import annotations

import warnings

import symengine as se
import symengine.lib.symengine_wrapper as _wrapper

#: The SymEngine releases whose internals this module is tested on: [low, high).
SYMENGINE_TESTED = ((0, 15), (0, 17))


def _release(version: str) -> tuple[int, ...]:
    parts = []
    for p in version.split("."):
        digits = "".join(ch for ch in p if ch.isdigit())
        if not digits:
            break
        parts.append(int(digits))
    return tuple(parts)


def _range_text() -> str:
    (a, b), (c, d) = SYMENGINE_TESTED
    return f">={a}.{b},<{c}.{d}"


def _internal(name: str):
    try:
        return getattr(_wrapper, name)
    except AttributeError:
        raise ImportError(
            f"dynsim needs symengine.lib.symengine_wrapper.{name}, which SymEngine "
            f"{se.__version__} does not have; dynsim is tested with symengine{_range_text()}: "
            f"install one of those (pip install 'symengine{_range_text()}')") from None


PyFunction = _internal("PyFunction")
Constant = _internal("Constant")
RealMPFR = getattr(se, "RealMPFR", None) or _internal("RealMPFR")

#: The classes of an applied undefined function f(k), by release.
UNDEFINED_FUNCTIONS: tuple[type, ...] = tuple(
    getattr(_wrapper, n) for n in ("FunctionSymbol", "AppliedUndef") if hasattr(_wrapper, n))
if not UNDEFINED_FUNCTIONS:
    _internal("AppliedUndef")  # raises, naming the release


def is_undefined_function(f) -> bool:
    """Whether a SymEngine expression is an applied undefined function such as f(k).

    The exact class is compared: SymEngine derives its PyFunction (a SymPy function it
    keeps opaque, such as besselj) from FunctionSymbol too.
    """
    return type(f) in UNDEFINED_FUNCTIONS


def symengine_outside_tested_range() -> str | None:
    """A sentence naming the installed SymEngine when it is outside :data:`SYMENGINE_TESTED`."""
    low, high = SYMENGINE_TESTED
    if low <= _release(se.__version__)[:2] < high:
        return None
    return (f"SymEngine {se.__version__} is installed, but dynsim relies on its internals and "
            f"is tested with symengine{_range_text()}")


if (_outside := symengine_outside_tested_range()) is not None:
    warnings.warn(_outside, stacklevel=2)


# -- SymPy: building a canonical Add or Mul without its flatten ------------------------------
# SymEngine's sums and products are canonical already, so converting one to SymPy only needs
# SymPy's own sort (``_addsort``/``_mulsort``, private) and ``_from_args``: half the cost of
# the constructor. Whether that still builds the very object the constructor builds is
# checked once here, on sums and products of the kinds the fast path takes; if it does not
# (or the names are gone), the constructors are used and only speed is lost.
def _sympy_sorts():
    import sympy as sp

    try:
        from sympy.core.add import _addsort
        from sympy.core.mul import _mulsort
    except ImportError:
        return None, None
    x, y, z = sp.symbols("x y z")
    f = sp.Function("f")
    samples = [[sp.sin(x), y**2, x * y, f(z), sp.Rational(1, 3) * z, sp.exp(y)],
               [z, sp.cos(y), x**3, sp.sqrt(x), f(x) * y]]
    try:
        for terms in samples:
            for sort, cls in ((_addsort, sp.Add), (_mulsort, sp.Mul)):
                for order in (terms, terms[::-1]):
                    args = list(order)
                    sort(args)
                    built = cls._from_args(args)
                    if built != cls(*order) or built.args != cls(*order).args:
                        return None, None
    except Exception:  # a changed private signature: use the constructors
        return None, None
    return _addsort, _mulsort


addsort, mulsort = _sympy_sorts()

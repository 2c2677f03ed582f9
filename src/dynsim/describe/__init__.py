"""Ways of describing a system: by its energies (Lagrangian) or by free bodies (Newton)."""

from .lagrangian import Derivation, DerivationStep, Lagrangian
from .newton import Newton

__all__ = ["Lagrangian", "Newton", "Derivation", "DerivationStep"]

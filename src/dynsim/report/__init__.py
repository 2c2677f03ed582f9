"""Presentation: readable text and LaTeX of equations, derivations and models."""

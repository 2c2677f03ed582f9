"""Numeric kernels: C code generated from the symbolic model, compiled once and cached."""

"""Closing loops: controllers, design, interconnection, sampled controllers, switched models."""

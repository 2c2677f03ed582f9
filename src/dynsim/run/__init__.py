"""Runs of a model: simulate and its trajectories, periodic steady states, sweeps, metrics
and the dense output."""

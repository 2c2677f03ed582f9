"""Studies of a StateSpace: sensitivities and fits."""

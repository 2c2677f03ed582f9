"""The symbolic model: equations of motion, their reduction, the state space."""

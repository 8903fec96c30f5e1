"""Closed-loop simulation: compiled kernels, settings, and the result object."""

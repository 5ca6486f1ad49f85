"""Experiments: scenarios, the closed loop, metrics and sweeps."""

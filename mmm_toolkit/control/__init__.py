"""Stability, policies and controllers on a compiled model."""

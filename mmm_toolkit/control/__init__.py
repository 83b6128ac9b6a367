"""Stability, policies, controllers and robot adapters."""

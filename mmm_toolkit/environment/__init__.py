"""Declared environments: a simulated participant's context written in the model file."""

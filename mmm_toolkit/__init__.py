"""mmm-toolkit: declarative Mathematical Models of Mind for model-based control of social robots."""

__version__ = "0.1.0"

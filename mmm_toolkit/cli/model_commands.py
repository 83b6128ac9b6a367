"""Commands on model files: validate, params, diagram, schema."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Placeholder until the spec lands."""

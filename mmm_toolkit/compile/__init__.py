"""Spec + path diagram -> compiled model (flat arrays) and the kernels that step it."""

from mmm_toolkit.compile.compiler import compile_model
from mmm_toolkit.compile.model import CompiledModel

__all__ = ["CompiledModel", "compile_model"]

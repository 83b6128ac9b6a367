"""A context by name: its simulated participants' environment and its default protocol."""

from __future__ import annotations

import re
from importlib import import_module
from typing import TYPE_CHECKING

from mmm_toolkit.errors import ContextError

if TYPE_CHECKING:
    from mmm_toolkit.participants import Environment
    from mmm_toolkit.protocol import Protocol

_CONTEXT_NAME = re.compile(r"[a-z_][a-z0-9_]*")


def load_context(name: str) -> tuple[Environment, Protocol]:
    """The environment and default protocol of `mmm_toolkit.contexts.<name>.simulation`."""
    if not _CONTEXT_NAME.fullmatch(name):
        raise ContextError(f"'{name}' is not a context name (lower-case letters, digits, _)")
    module_name = f"mmm_toolkit.contexts.{name}.simulation"
    try:
        module = import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not module_name.startswith(error.name):
            raise
        raise ContextError(
            f"context '{name}' has no simulated participants ({module_name} not found)"
        ) from None
    factory, protocol = (
        getattr(module, "environment", None),
        getattr(module, "default_protocol", None),
    )
    if not (callable(factory) and callable(protocol)):
        raise ContextError(f"{module_name} lacks environment() and default_protocol()")
    return factory(), protocol()

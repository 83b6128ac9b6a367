"""A model's simulation context: its declared environment, or its context's Python plug-in.

Commands that play sessions (``simulate-cohort``, ``control``, ``experiment``) take their
environment, training protocol and controlled session from here: the model file's
``environment`` section when it has one, else ``mmm_toolkit.contexts.<model.context>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mmm_toolkit.control.session_file import ControlSessionFile
from mmm_toolkit.errors import ContextError
from mmm_toolkit.participants import Environment
from mmm_toolkit.protocol import Protocol
from mmm_toolkit.spec.model import ModelSpec


@dataclass(frozen=True)
class SimulationContext:
    """Where a model's simulated participants live."""

    name: str  # the context's name, or "declared" for a model's own environment
    environment: Environment
    protocol: Protocol
    declared: bool  # the model file declares the environment

    def control_session(self, spec: ModelSpec, path: Path | None) -> tuple[ControlSessionFile, str]:
        """The controlled session: the file given, else the model's or the plug-in's."""
        from mmm_toolkit.control.session import read_session_file

        if path is None and spec.environment is not None:
            return spec.environment.session, "the model's environment.session"
        return read_session_file(path, self.name)


def simulation_context(spec: ModelSpec, context: str | None = None) -> SimulationContext:
    """The model's declared environment, or the plug-in of `context` (default model.context).

    A `context` other than the model's own (model.context) wins over its declared environment.
    """
    if spec.environment is not None and context in (None, spec.model.context):
        from mmm_toolkit.environment.play import DeclaredPlayer

        player = DeclaredPlayer(spec, spec.environment)
        own = spec.model.context or "declared"
        return SimulationContext(own, player, spec.environment.protocol, True)
    name = context or spec.model.context
    if name is None or not name:
        raise ContextError(
            f"model '{spec.model.name}' has neither an environment section nor a "
            "model.context; declare an environment (docs/environment.md) or give --context"
        )
    from mmm_toolkit.plugins import load_context

    environment, protocol = load_context(name)
    return SimulationContext(name, environment, protocol, False)

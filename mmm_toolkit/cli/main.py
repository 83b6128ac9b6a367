"""Entry point of `mmm`: builds the parser from the command modules, maps errors to exit codes."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from importlib import import_module

from mmm_toolkit import __version__
from mmm_toolkit.errors import MMMError, MMMWarning, shorten_words
from mmm_toolkit.plugins import COMMANDS_GROUP, loaded

# Each module defines `register(subparsers)`; the parser it adds sets `func` to a handler
# taking the parsed namespace and returning the exit code. Plug-ins (such as the chess
# context) add theirs through the entry points of mmm_toolkit.plugins.COMMANDS_GROUP.
COMMAND_MODULES = (
    "mmm_toolkit.cli.model_commands",
    "mmm_toolkit.cli.simulate_commands",
    "mmm_toolkit.cli.data_commands",
    "mmm_toolkit.cli.cohort_commands",
    "mmm_toolkit.cli.fit_commands",
    "mmm_toolkit.cli.identifiability_commands",
    "mmm_toolkit.cli.check_commands",
    "mmm_toolkit.cli.control_commands",
    "mmm_toolkit.cli.experiment_commands",
)

Handler = Callable[[argparse.Namespace], int]

#: Exit code of an unexpected exception (BSD sysexits' EX_SOFTWARE).
INTERNAL_ERROR = 70


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mmm", description="Mathematical Models of Mind for social robots."
    )
    parser.add_argument("--version", action="version", version=f"mmm-toolkit {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        import_module(name).register(subparsers)
    for register in loaded(COMMANDS_GROUP):
        register(subparsers)  # type: ignore[operator]
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning("")
        parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    return dispatch(args)


def dispatch(args: argparse.Namespace) -> int:
    """Run the command's handler; every way it can end becomes an exit code and one line."""
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning(f" {args.command}")
        return _run(args)


def _one_line_warning(command: str) -> Callable[..., None]:
    """A `warnings.showwarning` printing the toolkit's warnings as one line on stderr, after
    `mmm` and `command` (empty, or the command with a leading space)."""
    shown = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], *rest: object) -> None:
        if not issubclass(category, MMMWarning):
            shown(message, category, *rest)  # type: ignore[arg-type]
            return
        print(f"mmm{command}: {shorten_words(str(message))}", file=sys.stderr)

    return show


def _run(args: argparse.Namespace) -> int:
    handler: Handler = args.func
    try:
        return handler(args)
    except MMMError as error:
        print(f"mmm {args.command}: {error.one_line()}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print(f"mmm {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. `mmm params ... | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as error:  # a bug of ours: one line for the user, the trace on request
        if os.environ.get("MMM_DEBUG"):
            raise
        print(
            f"mmm {args.command}: internal error ({type(error).__name__}: {error}); "
            "please report it, with MMM_DEBUG=1 for the traceback",
            file=sys.stderr,
        )
        return INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())

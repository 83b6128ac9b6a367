"""The command-line reference in Markdown, generated from the parser of `mmm`.

`python -m mmm_toolkit.cli.reference -o docs/reference/cli.md` (run by `make docs`) writes
every command and subcommand: its usage, arguments, defaults and help, as argparse knows them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator, Sequence

from mmm_toolkit.cli.main import build_parser

#: Width of the usage lines, fixed so that the page does not depend on the terminal.
_WIDTH = 92


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of `parser` by name (argparse offers no public way to list them)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _summaries(parser: argparse.ArgumentParser) -> dict[str, str]:
    """The one-line help of each subcommand, as `mmm COMMAND --help` lists them."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return {choice.dest: choice.help or "" for choice in action._choices_actions}
    return {}


def _usage(parser: argparse.ArgumentParser) -> str:
    own = parser.formatter_class
    parser.formatter_class = lambda prog: own(prog, width=_WIDTH)  # type: ignore[call-arg]
    try:
        return parser.format_usage().removeprefix("usage: ").strip()
    finally:
        parser.formatter_class = own


def _metavar(action: argparse.Action, default: str) -> str:
    """The value's name as argparse's usage writes it: METAVAR, {a,b} or DEST."""
    if isinstance(action.metavar, tuple):
        return " ".join(action.metavar)
    if action.metavar is not None:
        return action.metavar
    if action.choices is not None:
        return "{" + ",".join(str(choice) for choice in action.choices) + "}"
    return default


def _name(action: argparse.Action) -> str:
    if action.option_strings:
        value = "" if action.nargs == 0 else " " + _metavar(action, action.dest.upper())
        return ", ".join(f"`{option}{value}`" for option in action.option_strings)
    return f"`{_metavar(action, action.dest)}`"


def _help(action: argparse.Action, prog: str) -> str:
    text = (action.help or "") % {**vars(action), "prog": prog}
    notes = []
    repeatable = isinstance(action, argparse._AppendAction) and "repeat" not in text
    if action.option_strings and repeatable:
        notes.append("repeatable")
    if action.nargs in ("*", "+"):
        notes.append("one or more" if action.nargs == "+" else "any number")
    return f"{text} ({'; '.join(notes)})" if notes else text


def _default(action: argparse.Action) -> str:
    if action.required:
        return "required"
    if action.default in (None, False, [], argparse.SUPPRESS) or action.nargs == 0:
        return ""
    return f"`{action.default}`"


def _cell(text: str) -> str:
    return " ".join(text.replace("|", "\\|").split())


def _arguments(parser: argparse.ArgumentParser) -> Iterator[str]:
    actions = [
        action
        for action in parser._actions
        if action.help != argparse.SUPPRESS
        and not isinstance(action, argparse._HelpAction | argparse._SubParsersAction)
    ]
    if not actions:
        return
    yield "| argument | default | help |"
    yield "|---|---|---|"
    for action in actions:
        cells = (_name(action), _default(action), _help(action, parser.prog))
        yield "| " + " | ".join(_cell(cell) for cell in cells) + " |"
    yield ""


def _command(parser: argparse.ArgumentParser, summary: str) -> Iterator[str]:
    yield f"## {parser.prog}"
    yield ""
    if summary:
        yield summary[0].upper() + summary[1:] + ("" if summary.endswith(".") else ".")
        yield ""
    yield "```text"
    yield _usage(parser)
    yield "```"
    yield ""
    if parser.description and parser.description != summary:
        yield " ".join(parser.description.split())
        yield ""
    yield from _arguments(parser)
    summaries = _summaries(parser)
    for name, sub in _subcommands(parser).items():
        yield from _command(sub, summaries.get(name, ""))


def _contents(parser: argparse.ArgumentParser, depth: int = 0) -> Iterator[str]:
    summaries = _summaries(parser)
    for name, sub in _subcommands(parser).items():
        anchor = sub.prog.replace(" ", "-")
        yield f"{'  ' * depth}- [`{sub.prog}`](#{anchor}): {summaries.get(name, '')}"
        yield from _contents(sub, depth + 1)


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The reference of every command of `parser` (default: `mmm`'s own), as Markdown."""
    parser = parser if parser is not None else build_parser()
    lines = [
        "# Command-line reference",
        "",
        "Generated from the parser of `mmm` by `python -m mmm_toolkit.cli.reference`: "
        "do not edit, run `make docs`. `mmm COMMAND --help` prints the same. Unless its "
        "help says otherwise, a command exits 0 on success, 1 on a problem in its input "
        "(one line naming the file, the place and the fix; see "
        "[common errors](../errors.md)), 2 on an unreadable input or a usage error, and 70 "
        "on an internal error (`MMM_DEBUG=1` shows the traceback).",
        "",
        *_contents(parser),
        "",
        *_command(parser, ""),
    ]
    return "\n".join(lines).rstrip() + "\n"


def write_page(
    generate: Callable[[], str], description: str, argv: Sequence[str] | None = None
) -> int:
    """The command line of a page generator: the page to `-o FILE`, or to stdout."""
    options = argparse.ArgumentParser(description=description)
    options.add_argument("-o", "--output", metavar="FILE", help="write to FILE, not stdout")
    args = options.parse_args(argv)
    text = generate()
    if args.output:
        from mmm_toolkit.output import write_text_atomically

        write_text_atomically(args.output, text)
    else:
        sys.stdout.write(text)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return write_page(cli_markdown, "Write the command-line reference.", argv)


if __name__ == "__main__":
    sys.exit(main())

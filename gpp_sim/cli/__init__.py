"""Command-line entry point ``gpp-sim``.

Each sub-command lives in its own module in this package with two functions:
``add_parser(subparsers)`` and ``execute(args) -> int``. Typed gpp_sim errors are
turned into one line on stderr and an exit code (2 bad input, 1 failed job).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import InputError, JobFailedError

COMMANDS = ("plan", "bench", "world", "run", "batch", "info", "compile")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, as the contract says
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``gpp-sim`` parser; with ``command`` (one of COMMANDS) only that sub-command is
    registered, so running it imports its own module and not every other command's
    (``bench`` alone pulls in scenarios, map generation and plotting)."""
    parser = _Parser(prog="gpp-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in (command,) if command in COMMANDS else COMMANDS:
        try:
            module = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def _one_line(exc: Exception) -> str:
    """The first line of an error (tool output such as ffmpeg's stderr can follow it)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # the first word names the sub-command (the top level has no options but --help)
    parser = build_parser(argv[0] if argv else None)
    args = parser.parse_args(argv)
    from ..config import one_line_warnings

    try:
        with one_line_warnings(f"gpp-sim {args.command}"):
            return int(args.execute(args) or 0)
    except InputError as exc:
        print(f"gpp-sim {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except JobFailedError as exc:
        print(f"gpp-sim {args.command}: failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"gpp-sim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

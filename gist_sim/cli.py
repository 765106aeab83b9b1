"""`gist-sim`: the command line. Each subcommand parses its arguments and calls the package.

A `GistSimError` (bad input, unstable simulation, missing renderer) is printed as one line
on stderr with exit status 2; nothing is written on failure.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from gist_sim.errors import GistSimError

#: name -> (help, function that adds the arguments, function that runs the command)
Command = tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]
COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, arguments: Callable[[argparse.ArgumentParser], None]):
    """Register a subcommand: `@command("extract", "...", add_extract_arguments)`."""

    def register(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        COMMANDS[name] = (help, arguments, run)
        return run

    return register


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gist-sim",
        description="Data-glove action gists transferred to a simulated Shadow hand.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (help_text, arguments, run) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        arguments(p)
        p.set_defaults(run=run)
    return parser


def run_cli(run: Callable[[], int]) -> int:
    """Run a command body, turning a `GistSimError` into one line on stderr and status 2."""
    try:
        return run()
    except GistSimError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_cli(lambda: args.run(args))


if __name__ == "__main__":
    sys.exit(main())

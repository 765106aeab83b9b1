"""The argument side of every command line here (`gist-sim` and the scripts): one-line argparse
errors (`ArgumentParser`) and the argument types the commands share."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from gist_sim.validate import MAX_BUDGET, MAX_COUNT, MAX_SCENES, MAX_SEED


def cap_selection(text: str) -> list[int]:
    """argparse type for `--cap N|all`: `all` or a table cap 1-4 -> the caps to run."""
    if text == "all":
        return [1, 2, 3, 4]
    if text in {"1", "2", "3", "4"}:
        return [int(text)]
    raise argparse.ArgumentTypeError(f"expected 1, 2, 3, 4 or all, got {text!r}")


def _whole_at_least(text: str, lowest: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lowest}, got {text!r}") from None
    if value < lowest:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lowest}, got {text!r}")
    return value


def _whole_in(text: str, lowest: int, highest: int) -> int:
    value = _whole_at_least(text, lowest)
    if value > highest:
        raise argparse.ArgumentTypeError(f"expected a whole number in [{lowest}, {highest}], got {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type for a count: a whole number in [1, MAX_COUNT]."""
    return _whole_in(text, 1, MAX_COUNT)


def scene_count(text: str) -> int:
    """argparse type for a number of perturbed scenes or copies: a whole number in [1, MAX_SCENES]."""
    return _whole_in(text, 1, MAX_SCENES)


def frame_count(text: str) -> int:
    """argparse type for a number of glove frames: a whole number >= 2 (a motion is a change
    between two frames)."""
    return _whole_at_least(text, 2)


def random_seed(text: str) -> int:
    """argparse type for a random seed: a whole number in [0, MAX_SEED] (numpy's generators take no
    negative one, CMA-ES none beyond MAX_SEED)."""
    return _whole_in(text, 0, MAX_SEED)


def rollout_budget(text: str) -> int:
    """argparse type for a search's rollouts: a whole number in [1, MAX_BUDGET]."""
    return _whole_in(text, 1, MAX_BUDGET)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors for `gist-sim` and every script; `--help` stays full.

    `prog: error: <argparse's message> (see prog --help)` on stderr, exit status 2. Its
    subcommand parsers are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")

    def parse_known_args(self, args=None, namespace=None):  # noqa: ANN001, ANN201 (argparse's signature)
        """argparse's, refusing first an empty argument (no option or file here takes one, and
        `Path("")` is the current folder, so `--out-dir ""` wrote into it) and an option given
        twice that keeps one value (`--seed 1 --seed 2` ran seed 2 alone)."""
        argv = sys.argv[1:] if args is None else [str(a) for a in args]
        commands = {name for action in self._actions if isinstance(action, argparse._SubParsersAction)
                    for name in action.choices}  # fmt: skip
        seen: dict[argparse.Action, str] = {}
        for i, arg in enumerate(argv):
            if arg in commands or arg == "--":  # the rest is the subcommand's (and its --help) or positional
                break
            if not arg.strip() or (arg.startswith("--") and arg.endswith("=")):
                where = f"in {arg}" if arg.strip() else f"after {argv[i - 1]}" if i else "first"
                self.error(f"an empty argument {where}: give a value")
            option = arg.split("=", 1)[0]
            action = self._option_string_actions.get(option)
            if isinstance(action, argparse._StoreAction):  # append, count and flags may repeat
                if action in seen:
                    also = "" if seen[action] == option else f" (as {seen[action]})"
                    values = " with all its values" if action.nargs in ("+", "*") else ""
                    self.error(f"{option} is given twice{also}: give it once{values}")
                seen[action] = option
        return super().parse_known_args(argv, namespace)


def add_update_committed(parser: argparse.ArgumentParser, committed: str) -> None:
    """`--update-committed`: write into the checkout's committed `committed` instead of out/."""
    parser.add_argument(
        "--update-committed",
        action="store_true",
        help=f"rewrite the committed {committed} (default: the same path under out/)",
    )


def refuse_outputs_with_update_committed(
    parser: argparse.ArgumentParser, args: argparse.Namespace, *options: str
) -> None:
    """`--update-committed` decides where the outputs go: refuse it beside an output option given
    (`options`, e.g. "--out"), which would otherwise win silently."""
    if not args.update_committed:
        return
    given = [o for o in options if getattr(args, o.lstrip("-").replace("-", "_")) is not None]
    if given:
        parser.error(f"--update-committed rewrites the committed files: leave out {', '.join(given)}")

"""`gist-sim`: the command line. Each subcommand parses its arguments and calls the package.

Every failure reaches the user as one line on stderr with exit status 2: a bad argument
(`ArgumentParser`, which the scripts in scripts/ use too), a `GistSimError` (bad input,
unstable simulation, missing renderer) or an OSError (`run_cli`). Outputs are checked before
any work (`gist_sim.files.check_outputs`: never over an input) and nothing is written on failure.

Modules: `arguments` (`ArgumentParser`, the shared argument types), `running` (`run_cli`),
`commands` (the subcommands); the names the scripts and tests use are importable from
`gist_sim.cli`.
"""

from __future__ import annotations

from gist_sim.cli.arguments import (
    ArgumentParser,
    add_update_committed,
    cap_selection,
    frame_count,
    positive_int,
    random_seed,
    refuse_outputs_with_update_committed,
    rollout_budget,
    scene_count,
)
from gist_sim.cli.commands import COMMANDS, SUMMARY_MOTIONS, build_parser, command, main
from gist_sim.cli.running import TRACEBACK_VARIABLE, run_cli

__all__ = [
    "COMMANDS", "SUMMARY_MOTIONS", "TRACEBACK_VARIABLE", "ArgumentParser", "add_update_committed",
    "build_parser", "cap_selection", "command", "frame_count", "main", "positive_int", "random_seed",
    "rollout_budget", "refuse_outputs_with_update_committed", "run_cli", "scene_count",
]  # fmt: skip

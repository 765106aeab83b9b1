"""Running a command: every failure reaches the user as one line on stderr with exit status 2
(`run_cli`), Ctrl-C and SIGTERM clean up, warnings print as one line each."""

from __future__ import annotations

import os
import sys
import traceback
import warnings
from collections.abc import Callable

from gist_sim.errors import GistSimError
from gist_sim.files import Terminated, remove_made_folders, terminate_cleanly

#: Set this environment variable to get the traceback of an unexpected error (a bug).
TRACEBACK_VARIABLE = "GIST_SIM_TRACEBACK"
#: The status of a command whose output pipe was closed by its reader: 128 + SIGPIPE, the
#: shell's status of a tool that SIGPIPE ended.
SIGPIPE_STATUS = 141


def run_cli(run: Callable[[], int]) -> int:
    """Run a command body; every failure becomes one line on stderr and status 2.

    `GistSimError` and OSError are printed as they are, a MemoryError as out of memory; any
    other exception is a bug, named in one line with the hint to rerun with
    GIST_SIM_TRACEBACK=1. A closed output pipe (`| head`) ends it quietly with status 141.
    Ctrl-C exits 130 and SIGTERM 143, both after the temporary files being written are
    removed. Warnings (e.g. a
    glove recording with repeated frames) are printed as one line each. Output folders the
    command created and left empty are removed when it fails.
    """
    status = _run_reporting(run)
    remove_made_folders(keep=status == 0)
    return status


def _run_reporting(run: Callable[[], int]) -> int:
    """`run()`'s status, or the status of the failure it raised, reported in one line."""
    with warnings.catch_warnings(), terminate_cleanly():
        warnings.simplefilter("always")
        warnings.showwarning = _print_warning
        try:
            status = run()
            sys.stdout.flush()  # a reader that went away (`| head`) shows here, not at exit
            return status
        except BrokenPipeError:
            # The reader closed the pipe: stop quietly, as a shell tool killed by SIGPIPE does
            # (and keep the interpreter's last flush from reporting it again).
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return SIGPIPE_STATUS
        except GistSimError as error:
            return _fail(str(error))
        except OSError as error:
            where = f"{error.filename}: " if error.filename else ""
            return _fail(f"{where}{error.strerror or error}")
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return 130
        except Terminated:
            print("terminated", file=sys.stderr)
            return 143
        except MemoryError as error:  # too much asked for (frames, samples), not a bug
            return _fail(f"out of memory: {error}; ask for less")
        except Exception as error:  # a bug: still one line, the traceback on request
            if os.environ.get(TRACEBACK_VARIABLE):
                traceback.print_exc()
            return _fail(
                f"unexpected {type(error).__name__}: {error} (a bug: rerun with {TRACEBACK_VARIABLE}=1 "
                "and report the traceback)"
            )


def _fail(message: str) -> int:
    print(f"error: {' '.join(message.split())}", file=sys.stderr)
    return 2


def _print_warning(message: Warning | str, *_: object, **__: object) -> None:
    print(f"warning: {message}", file=sys.stderr)

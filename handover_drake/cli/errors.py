"""The command lines' one error style: ``error: ...`` on stderr and exit status 2 for bad
input (a missing or corrupt file, a bad option value, a missing extra), 1 when the command
ran but nothing succeeded, 0 otherwise."""

from __future__ import annotations

import signal
import sys
from typing import Callable

EXIT_OK, EXIT_NOTHING_SUCCEEDED, EXIT_BAD_INPUT = 0, 1, 2
BAD_INPUT_ERRORS = (ValueError, FileNotFoundError, ImportError)


def fail(message: str, status: int = EXIT_BAD_INPUT) -> int:
    """Prints ``error: message`` to stderr; returns ``status``."""
    print(f"error: {message}", file=sys.stderr)
    return status


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # unwinds like Ctrl-C: worker pools are terminated


def run_command(main: Callable[[], object]) -> None:
    """Runs ``main`` as a command: SIGTERM unwinds like Ctrl-C, bad input is an ``error:``
    line with status 2, an int result is the exit status."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        result = main()
    except BAD_INPUT_ERRORS as error:
        sys.exit(fail(str(error)))
    sys.exit(result if isinstance(result, int) else EXIT_OK)

"""The ``ompl-infograsp`` console script's entry point: Ctrl-C / SIGTERM handling first, then the
command line (:mod:`.cli`).

The command line's own imports (argparse, the config and planning modules) take tens of
milliseconds; a signal in that window used to end in a ``KeyboardInterrupt`` traceback (exit 1),
or, for a command started in the background by a shell (SIGINT inherited as ignored), was lost
and the run went on to write its outputs and exit 0. :func:`entry` installs
:func:`.interrupts.install` before importing them, so a signal from then on stops the command with
one line and 130 / 143, as it does later on. Only the interpreter's own start-up (``site``, the
venv's ``.pth`` files) remains before it.
"""

from __future__ import annotations

import os
import sys

from . import interrupts


def entry() -> None:
    """Console entry point (``[project.scripts]``): :func:`.cli.entry` with the signal handlers
    installed before :mod:`.cli` is imported."""
    interrupts.install()
    try:
        from .cli import entry as run_command
    except KeyboardInterrupt as exc:
        interrupts.clear()
        sys.stderr.write(f"ompl-infograsp: interrupted ({exc}); nothing was written\n")
        sys.stderr.flush()
        os._exit(interrupts.exit_code(exc))
    run_command()

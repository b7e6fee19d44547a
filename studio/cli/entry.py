"""The command line's entry point, for ``python -m studio`` and the ``fatigue-studio`` script:
signals are handled before anything slow is imported, so a stop at any moment of the start
is one line and the exit status of a stopped command (130 or 143)."""

import sys

from studio.cli.args import command_of, stopped  # light: what a stop during the start needs
from studio.lifetime import stop_on_signals


def run() -> int:
    """Install the signal handlers, then load and run the command line."""
    stop_on_signals()
    try:
        from studio.cli.main import main  # (after the signal handlers, on purpose)
    except KeyboardInterrupt as exc:          # a signal while the command line itself loads
        return stopped(command_of(sys.argv[1:]), exc)
    return main()

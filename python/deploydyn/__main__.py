"""``python -m deploydyn`` is the ``deploydyn`` command."""

import os
import signal
import sys


def _leave(code: int) -> None:
    """Exit with `code` at once after an interrupt was reported: a repeat of the signal, or the
    interpreter's own handling of a caught KeyboardInterrupt at shutdown, must not turn the exit
    into a kill by the signal (exit -2 instead of 130)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    for f in (sys.stdout, sys.stderr):
        try:
            f.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package is imported, before main() listens
    sys.stderr.write("deploydyn: interrupted by SIGINT; nothing written\n")
    _leave(130)
try:
    code = main()
except KeyboardInterrupt:  # a second Ctrl-C after main() reported the first
    code = 130
if code >= 128:  # interrupted and reported
    _leave(code)
sys.exit(code)

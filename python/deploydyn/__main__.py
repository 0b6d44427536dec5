"""``python -m deploydyn`` is the ``deploydyn`` command."""

import signal
import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package is imported, before main() listens
    sys.stderr.write("deploydyn: interrupted by SIGINT; nothing written\n")
    sys.exit(130)
try:
    code = main()
except KeyboardInterrupt:  # a second Ctrl-C after main() reported the first
    code = 130
if code >= 128:  # interrupted and reported: a late repeat of the signal must not kill the exit
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
sys.exit(code)

"""``python -m deploydyn`` is the ``deploydyn`` command."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package is imported, before main() listens
    sys.stderr.write("deploydyn: interrupted by SIGINT; nothing written\n")
    sys.exit(130)
sys.exit(main())

"""``python -m deploydyn`` is the ``deploydyn`` command."""

import sys

from .cli import main

sys.exit(main())

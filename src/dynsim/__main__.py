"""``python -m dynsim``: the command line (see :mod:`dynsim.cli`)."""

import sys

from .cli import main

sys.exit(main())

"""``python -m dynsim``: the command line (see :mod:`dynsim.files.cli`)."""

import sys

from .files.cli import main

sys.exit(main())

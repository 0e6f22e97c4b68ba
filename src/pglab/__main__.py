"""``python -m pglab``: the ``pglab`` command (see :mod:`pglab.cli`)."""

import sys

from pglab.cli import main

sys.exit(main())

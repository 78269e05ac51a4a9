"""``python -m tumbler ...``: the ``tumbler`` command line (see :mod:`tumbler.cli`)."""

import sys

from tumbler.cli import main

sys.exit(main())

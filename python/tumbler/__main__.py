"""``python -m tumbler ...``: the ``tumbler`` command line (see :mod:`tumbler.cli`)."""

import sys

from tumbler.cli import main

if __name__ == "__main__":  # also importable, as every module of the package
    sys.exit(main())

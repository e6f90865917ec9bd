"""``python -m ihmkit``: the ``ihmkit`` console script."""

import sys

from ihmkit.cli import main

if __name__ == "__main__":
    sys.exit(main())

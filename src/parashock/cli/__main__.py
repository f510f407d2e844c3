"""``python -m parashock.cli``: the command line, as the ``parashock`` script."""

import sys

from parashock.cli import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``python -m parashock``: the command line, as the ``parashock`` script."""

from parashock.cli import main

if __name__ == "__main__":
    raise SystemExit(main())

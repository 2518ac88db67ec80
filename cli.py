"""dl — the command line, as the repository's entry point (``python cli.py verify intermediate``).

The command line itself lives in :mod:`dl.cli`, inside the package, so an installed wheel has
no top-level module ``cli`` that a user's own ``cli.py`` could shadow (or be shadowed by)."""
import sys

from dl.cli import main

if __name__ == "__main__":
    sys.exit(main())

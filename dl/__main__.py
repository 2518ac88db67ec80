"""``python -m dl ...`` is ``dl ...``."""
import sys

from dl.cli import main

if __name__ == "__main__":
    sys.exit(main())

"""``python -m cdpr_sym``: the same as the ``cdpr-sym`` command."""

import sys

from cdpr_sym.cli import main

if __name__ == "__main__":  # not when a worker process re-imports the main module
    sys.exit(main())

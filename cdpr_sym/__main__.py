"""``python -m cdpr_sym``: the same as the ``cdpr-sym`` command."""

import sys

from cdpr_sym.cli import main

sys.exit(main())

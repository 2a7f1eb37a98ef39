"""``python -m lunar_cat``: the same command line as the ``lunar_cat`` script."""

import sys

from .cli import main

sys.exit(main())

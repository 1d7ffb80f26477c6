"""``python -m coopgvf.cli``: the console script ``coopgvf``."""

import sys

from coopgvf.cli.program import main

sys.exit(main())

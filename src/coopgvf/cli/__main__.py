"""``python -m coopgvf.cli``: the console script ``coopgvf``."""

import sys

from coopgvf.cli.app import main

sys.exit(main())

"""``python -m fuzzynav``: the command line."""

import sys

from fuzzynav.cli import main

sys.exit(main())

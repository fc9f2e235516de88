"""``python -m harps`` is the same as ``harps``."""

import sys

from harps.cli.main import main

sys.exit(main())

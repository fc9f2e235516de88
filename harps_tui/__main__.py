"""``python -m harps_tui`` is the same as ``harps``."""

import sys

from harps_tui.cli import main

sys.exit(main())

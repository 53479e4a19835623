"""``python -m pts_torchrl``: the same command line as ``pts-torchrl``."""
from __future__ import annotations

import sys

from pts_torchrl.cli import main

sys.exit(main())

"""``python -m metaopt.report SWEEP_DIR...`` (see :mod:`metaopt.report.cli`)."""

import sys

from metaopt.report.cli import main

sys.exit(main())

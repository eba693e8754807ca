"""``python -m gandi.report``: the report on a sweep (gandi.report.sweep_report)."""

import sys

from gandi.report.sweep_report import main

sys.exit(main())

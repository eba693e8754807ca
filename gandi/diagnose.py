"""``python -m gandi.diagnose [overrides]``: the search regime and failure anatomy (gandi.run.diagnose)."""

import sys

from gandi.run.cli import resolve_printed_config
from gandi.run.diagnose import main

if __name__ == "__main__":
    sys.argv[1:] = resolve_printed_config(sys.argv[1:])
    main()

"""``python -m gandi.diagnose [overrides]`` (the ``gandi-diagnose`` script): the search regime
and failure anatomy on held-out instances (gandi.run.diagnose)."""

import sys

from gandi.run.cli import resolve_printed_config
from gandi.run.diagnose import main


def cli() -> None:
    """The ``gandi-diagnose`` console script, as ``python -m gandi.diagnose``."""
    sys.argv[1:] = resolve_printed_config(sys.argv[1:])
    main()


if __name__ == "__main__":
    cli()

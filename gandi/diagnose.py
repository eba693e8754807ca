"""``python -m gandi.diagnose [overrides]`` (the ``gandi-diagnose`` script): the search regime
and failure anatomy on held-out instances (gandi.run.diagnose)."""

import sys

from gandi.run.cli import asks_for_help, command_line, help_page


def cli() -> None:
    """The ``gandi-diagnose`` console script, as ``python -m gandi.diagnose``."""
    if asks_for_help(sys.argv[1:]):
        print(help_page())
        return
    sys.argv[1:] = command_line(sys.argv[1:])
    from gandi.run.diagnose import main  # torch and pybullet: not imported to print --help

    main()


if __name__ == "__main__":
    cli()

"""``python -m gandi.diagnose``."""

from gandi.diagnose import cli

if __name__ == "__main__":
    cli()

"""``python -m gandi.report``: the report on a sweep (gandi.report.sweep_report)."""

from gandi.report.command import cli

cli()

"""Reports and figures on finished runs: ``python -m gandi.report <multirun folder>``."""

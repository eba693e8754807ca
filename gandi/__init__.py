"""gandi: learning action-sampling distributions from search experience (GANDI, AAAI 2018)."""

__version__ = "0.1.0"

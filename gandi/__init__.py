"""gandi: learning action-sampling distributions from search experience (GANDI, AAAI 2018)."""

from gandi import resolvers

__version__ = "0.1.0"
resolvers.register()

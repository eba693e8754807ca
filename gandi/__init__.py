"""gandi: learning action-sampling distributions from search experience (GANDI, AAAI 2018)."""

import os
import sys

# numpy's OpenBLAS runs one thread unless the environment says otherwise, as torch runs the
# config's ``threads`` (1): the matrices here are small, and BLAS threads beside evaluation
# workers or parallel jobs oversubscribe the cores (docs/sir.md has the measurement). It only
# takes effect before numpy is imported, which is why it is here.
if "numpy" not in sys.modules:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from gandi.config import resolvers  # noqa: E402

__version__ = "0.1.0"
resolvers.register()

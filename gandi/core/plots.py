"""Matplotlib figures (headless): generated samples against target samples."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


def sample_scatter(
    targets: np.ndarray,
    generated: np.ndarray,
    title: str = "",
    low: np.ndarray | None = None,
    high: np.ndarray | None = None,
) -> Figure:
    """Targets in green, generated in blue, the paper's colours; the first two action dims (a
    one-dimensional action: histograms of it)."""
    fig, ax = plt.subplots(figsize=(4, 3.2), dpi=100)
    if generated.shape[1] == 1:
        span = (float(low[0]), float(high[0])) if low is not None and high is not None else None
        ax.hist(generated[:, 0], bins=30, range=span, density=True, alpha=0.5, color="tab:blue", label="generated")
        ax.hist(targets[:, 0], bins=30, range=span, density=True, alpha=0.5, color="tab:green", label="target")
    else:
        ax.scatter(generated[:, 0], generated[:, 1], s=4, alpha=0.4, c="tab:blue", label="generated")
        ax.scatter(targets[:, 0], targets[:, 1], s=8, alpha=0.8, c="tab:green", label="target")
        if low is not None and high is not None:
            ax.set_xlim(low[0], high[0])
            ax.set_ylim(low[1], high[1])
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return fig

"""The report's ``anytime.png``: success against sampled actions, arm checks and seconds, one
step curve per job (``results.json``'s ``success_by_budget``), coloured by model; CPU and
wall-clock seconds each have a panel."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure

from gandi.core.plots import plt
from gandi.plan.anytime import UNITS

AXIS_LABELS = {
    "samples": "sampled actions",
    "checks": "arm checks (IK + collision)",
    "seconds": "CPU seconds",
    "wall_seconds": "wall-clock seconds",
}


def anytime_figure(curves: Sequence[tuple[str, Mapping[str, Any]]], colours: Mapping[str, str], title: str) -> Figure:
    """``curves``: (model, success_by_budget) per job, in the order the legend should list them."""
    fig, axes = plt.subplots(1, len(UNITS), figsize=(4 * len(UNITS), 3.2), dpi=100)
    labelled: set[str] = set()
    for model, by_unit in curves:
        for ax, unit in zip(axes, UNITS):
            rows = by_unit.get(unit) or []
            if not rows:
                continue
            budgets, rates = zip(*rows)
            ax.step(
                [0.0, *budgets],
                [0.0, *rates],
                where="post",
                color=colours.get(model, "0.2"),
                alpha=0.8,
                label=None if model in labelled else model,
            )
        labelled.add(model)
    for ax, unit in zip(axes, UNITS):
        ax.set_xlabel(AXIS_LABELS[unit])
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    return fig

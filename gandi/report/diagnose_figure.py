"""The figure of ``gandi.diagnose``: per depth, each sampler's feasible and dead-end shares, and
the uniform sampler's success rate against the count budget."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from matplotlib.figure import Figure

from gandi.core.plots import plt


def diagnostics_figure(out: Mapping[str, Any]) -> Figure:
    fig, (by_depth, by_budget) = plt.subplots(1, 2, figsize=(9, 3.4), dpi=100)
    for i, (name, rows) in enumerate(out["by_depth"].items()):
        colour = f"C{i}"
        depths = range(len(rows))
        by_depth.plot(depths, [_pct(r["feasible_fraction"]) for r in rows], "o-", c=colour, label=f"{name}: feasible")
        by_depth.plot(
            depths,
            [_pct(r["dead_end_fraction"]) for r in rows],
            "s--",
            c=colour,
            label=f"{name}: dead ends among feasible",
        )
    by_depth.set(
        xlabel="depth (actions taken)",
        ylabel="% of samples",
        ylim=(0, 100),
        title=f"{out['domain']}: samples at rollout states",
    )
    by_depth.legend(fontsize=7)
    rows = out["uniform_success_by_budget"]
    budgets = [r["max_samples"] for r in rows]
    by_budget.plot(budgets, [100 * r["rate"] for r in rows], "o-", c="C0", label="uniform")
    by_budget.fill_between(
        budgets,
        [100 * r["ci95_low"] for r in rows],
        [100 * r["ci95_high"] for r in rows],
        color="C0",
        alpha=0.2,
        label="95% CI (Wilson)",
    )
    by_budget.axvline(out["planner"]["max_samples"], c="grey", ls=":", label="planner budget")
    by_budget.set(
        xlabel="sampled actions (budget)",
        ylabel="% solved",
        ylim=(0, 100),
        title=f"uniform success, {out['instances']} instances",
    )
    by_budget.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _pct(value: float | None) -> float:
    return float("nan") if value is None else 100 * value

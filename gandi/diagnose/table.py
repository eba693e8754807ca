"""The diagnostics' readable summary, for the log."""

from __future__ import annotations

from typing import Any


def format_table(out: dict[str, Any]) -> str:
    """The readable summary written to the log."""
    pct = lambda v: "  –  " if v is None else f"{100 * v:4.0f}%"  # noqa: E731
    lines = [
        f"{out['domain']}: {out['instances']} instances from seed {out['seed_start']}, planner "
        f"{out['planner']['policy']} (k={out['planner']['k']}, penalty {out['planner']['reconsider_penalty']}), "
        f"{out['planner']['max_samples']} samples",
        f"solver: {out['solver']['method']}; {out['solver']['dead_ends']} dead ends of "
        f"{out['solver']['questions']} questions",
        "depth  " + "  ".join(f"{name[:10]:>10s} feas  dead  noprog" for name in out["by_depth"]),
    ]
    depth_count = max(len(rows) for rows in out["by_depth"].values())
    for d in range(depth_count):
        cells = []
        for rows in out["by_depth"].values():
            r = (
                rows[d]
                if d < len(rows)
                else {"states": 0, "feasible_fraction": None, "dead_end_fraction": None, "no_progress_fraction": None}
            )
            cells.append(
                f"{r['states']:4d} states {pct(r['feasible_fraction'])} {pct(r['dead_end_fraction'])} "
                f"{pct(r['no_progress_fraction'])}"
            )
        lines.append(f"{d:5d}  " + "  ".join(cells))
    lines.append(
        "uniform success by budget: "
        + ", ".join(f"{r['max_samples']}: {100 * r['rate']:.0f}%" for r in out["uniform_success_by_budget"])
    )
    lines.append(
        f"at {out['planner']['max_samples']} samples: uniform {100 * out['uniform_success_rate']:.0f}% "
        f"[{100 * out['uniform_ci95'][0]:.0f}, {100 * out['uniform_ci95'][1]:.0f}]; "
        f"n_off/n_on {_fmt(out['off_on_ratio'])}, mean tree {out['mean_tree_size']:.1f} nodes"
    )
    lines.append(
        f"failed budget: {pct(out['failed_budget_below_dead_ends'])} at dead ends, "
        f"{pct(out['failed_budget_infeasible_at_live'])} infeasible at live states, "
        f"{pct(out['failed_budget_feasible_at_live'])} feasible at live states "
        f"({out['failed_searches']} failed searches)"
    )
    if "learned" in out:
        ln = out["learned"]
        lines.append(
            f"{ln['model']}: {100 * ln['success_rate']:.0f}%; n_off/n_on {_fmt(ln['off_on_ratio'])}; failed "
            f"budget {pct(ln['failed_budget_below_dead_ends'])} at dead ends, "
            f"{pct(ln['failed_budget_infeasible_at_live'])} infeasible at live states"
        )
    ranking = out.get("ranking") or {}
    scores = [name for name in ranking if isinstance(ranking[name], dict)]
    if scores:
        lines.append(
            f"ranking of uniform's {ranking['draws']} draws at the rollout states (AUC): "
            + "; ".join(
                f"{name} feasible {_fmt(ranking[name]['feasible_auc'])}, live {_fmt(ranking[name]['live_auc'])}"
                for name in scores
            )
        )
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"

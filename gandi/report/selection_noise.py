"""How well the paper's checkpoint selection predicts the held-out result.

Selection scores each tested epoch on ``eval.select_trials`` instances (10 in the paper) and
keeps the best. Over a sweep's learned jobs this compares the chosen epoch's selection score
with the held-out success rate of the same weights: a Spearman rank correlation near 1 means
the 10 trials rank the jobs as the 100 held-out instances do; the chosen epoch's score is
also an optimistic estimate (the maximum over the tested epochs), so the mean gap is shown.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def ranks(values: Sequence[float]) -> np.ndarray:
    """Ranks from 1, ties given their average rank."""
    v = np.asarray(values, dtype=float)
    order = np.argsort(v, kind="stable")
    out = np.empty(len(v))
    out[order] = np.arange(1, len(v) + 1)
    for value in np.unique(v):
        tied = v == value
        out[tied] = out[tied].mean()
    return out


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (Pearson's on average ranks); None when either side is constant."""
    if len(x) != len(y):
        raise ValueError("spearman: x and y differ in length")
    rx, ry = ranks(x), ranks(y)
    if len(rx) < 2 or rx.std() == 0 or ry.std() == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def selection_rows(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """(model, episodes, seed, chosen epoch's selection score, held-out rate) of each learned job."""
    rows = []
    for r in results:
        chosen, scores = r.get("chosen_epoch"), r.get("selection") or {}
        if chosen is None or str(chosen) not in {str(k) for k in scores}:
            continue
        score = {str(k): v for k, v in scores.items()}[str(chosen)]
        rows.append(
            {
                "model": r["model"],
                "episodes": r["episodes"],
                "seed": r["seed"],
                "selection": float(score),
                "held_out": float(r["success_rate"]),
            }
        )
    return rows


def selection_text(results: Sequence[dict[str, Any]]) -> str:
    """The rank correlation over all learned jobs and per model, and the optimism of the chosen score."""
    rows = selection_rows(results)
    if not rows:
        return "no learned job with a selection record\n"

    def line(label: str, part: list[dict[str, Any]]) -> str:
        rho = spearman([r["selection"] for r in part], [r["held_out"] for r in part])
        gap = np.mean([r["selection"] - r["held_out"] for r in part])
        shown = "-" if rho is None else f"{rho:+.2f}"
        return f"{label:16s} {len(part):4d} {shown:>8s} {gap:+13.2f}"

    lines = [f"{'jobs':16s} {'n':>4s} {'spearman':>8s} {'score - held':>13s}", line("all learned", rows)]
    for model in dict.fromkeys(r["model"] for r in rows):
        lines.append(line(model, [r for r in rows if r["model"] == model]))
    return "\n".join(lines) + "\n"

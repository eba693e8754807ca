"""The report on a sweep of the toy (``domain=toy_gmm``), which ``gandi.report.sweep_report``
hands over to when every finished job is a toy run:

    results.csv   one row per finished job: its distance to p (energy distance, with the floor
                  two samples of p show), MMD, off-mode mass and the ratio's error
    summary.txt   model x n_p -> median distance to p and mean off-mode mass over seeds
    toy.png       distance to p and off-mode mass against n_p, the toy's amount of on-target
                  data (its training episodes), one curve per model: median and mean over the
                  seeds, the band from the lowest to the highest seed
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.io import atomic_write_text
from gandi.core.plots import plt
from gandi.report.sweep_results import FinishedJob, Sweep, csv_text, run_name

TOY_COLUMNS = (
    "model",
    "n_p",
    "n_q",
    "seed",
    "distance_to_p",
    "distance_floor",
    "mmd_to_p",
    "off_mode_fraction",
    "w_error",
    "job",
)
# (results key, panel title, how the seeds are pooled)
PANELS: tuple[tuple[str, str, Callable[[Sequence[float]], float]], ...] = (
    ("distance_to_p", "distance to p (energy distance), median", statistics.median),
    ("off_mode_fraction", "off-mode mass (samples in the mode p lacks), mean", statistics.fmean),
)


def is_toy(results: Mapping[str, Any]) -> bool:
    return "distance_to_p" in results


def toy_rows(jobs: Sequence[FinishedJob], model_rank: Callable[[str], Any]) -> list[dict[str, Any]]:
    """One row per finished job, by model, n_p, seed."""
    rows = [{**{k: job.results.get(k) for k in TOY_COLUMNS}, "job": run_name(job.folder)} for job in jobs]
    return sorted(rows, key=lambda r: (model_rank(r["model"]), r["n_p"], r["seed"], r["job"]))


def _groups(rows: Sequence[dict[str, Any]]) -> dict[str, dict[int, list[dict[str, Any]]]]:
    """rows by model, then by n_p (in the rows' order)."""
    out: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for r in rows:
        out.setdefault(r["model"], {}).setdefault(int(r["n_p"]), []).append(r)
    return out


def toy_summary(rows: Sequence[dict[str, Any]]) -> str:
    """model x n_p -> median distance to p / mean off-mode mass (seeds)."""
    groups = _groups(rows)
    columns = sorted({n for by_n in groups.values() for n in by_n})
    header = ["model \\ n_p (distance to p / off-mode)", *map(str, columns)]
    body = []
    for model, by_n in groups.items():
        cells = []
        for n in columns:
            g = by_n.get(n, [])
            distance = statistics.median(r["distance_to_p"] for r in g) if g else None
            off = statistics.fmean(r["off_mode_fraction"] for r in g) if g else None
            cells.append("" if not g else f"{distance:.3f} / {off:.3f} ({len(g)} seeds)")
        body.append([model, *cells])
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in [header, *body]) + "\n"


def toy_figure(rows: Sequence[dict[str, Any]], colours: Mapping[str, str]):
    """Each panel's metric against n_p, one line per model, the seeds' range shaded."""
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.6 * len(PANELS), 3.4), dpi=110)
    for model, by_n in _groups(rows).items():
        n_p = np.array(sorted(by_n), float)
        for ax, (key, title, pool) in zip(axes, PANELS):
            values = [[float(r[key]) for r in by_n[int(n)]] for n in n_p]
            centre = np.array([pool(v) for v in values])
            low, high = np.array([min(v) for v in values]), np.array([max(v) for v in values])
            colour = colours.get(model)
            ax.plot(n_p, centre, marker="o", markersize=4, color=colour, label=model)
            ax.fill_between(n_p, low, high, color=colour, alpha=0.2, linewidth=0)
            if len(n_p) == 1:  # a band of zero width does not show
                ax.errorbar(n_p, centre, yerr=[centre - low, high - centre], color=colour, capsize=3, linewidth=1)
            ax.set_title(title, fontsize=9)
    for ax in axes:
        ax.set_xlabel("on-target samples n_p (the toy's training episodes)")
        ax.set_ylim(bottom=0.0)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def write_toy_report(
    sweep: Sweep,
    out: Path,
    model_rank: Callable[[str], Any],
    colours: Mapping[str, str],
    say: Callable[[str], None],
    save_figure: Callable[[Any, Path], Path],
) -> list[Path]:
    """results.csv, summary.txt and toy.png of a toy sweep into ``out``."""
    rows = toy_rows(sweep.finished, model_rank)
    written = [atomic_write_text(out / "results.csv", csv_text(rows, TOY_COLUMNS))]
    table = toy_summary(rows)
    say(table)
    written.append(atomic_write_text(out / "summary.txt", table))
    written.append(save_figure(toy_figure(rows, colours), out / "toy.png"))
    return written

"""Learned samplers against uniform in pairs: the same instances, the same planner streams.

A learned run evaluates its sampler and the uniform sampler on the same held-out instances
with the same planner streams (``eval.compare_uniform``) and keeps every search in trials.csv
(``gandi.plan.outcomes``). A replicate is a dataset (the run's own episodes, named by the first
instance seed they were collected from) and a net trained on it. Per cell (domain, sampler,
episodes) this module gives each dataset's rates and their paired difference, and over the
datasets the mean difference with a 95% interval from a two-level paired bootstrap: datasets
resampled, then the paired searches within each.

Rates are given at three equal budgets:
- ``samples``: as evaluated (both samplers under the planner's count budget; sir draws M·k
  candidates per expansion and is charged the k it returns);
- ``checks`` and ``seconds``: a search counts as solved within budget b if it succeeded having
  needed at most b, where b is the smaller of the two samplers' median spending over their
  failed searches (the budget a typical failed search of either reached). A search the sample
  budget stopped before it spent b counts as failed, so both rates are lower bounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gandi.plan.anytime import success_by_budget
from gandi.plan.outcomes import TRIALS_FILE, Outcome, read_outcomes
from gandi.plan.search import Budget

UNIFORM = "uniform"
UNITS = ("samples", "checks", "seconds")
BOOTSTRAP_DRAWS = 4000
BOOTSTRAP_SEED = 20261220


def sampler_label(results: dict[str, Any]) -> str:
    """A run's sampler as the report names it: the model, and the context when not the paper's ω."""
    context = results.get("context")
    return results["model"] if context in (None, "omega") else f"{results['model']}/{context}"


def dataset_label(results: dict[str, Any]) -> str:
    """The run's dataset: the first instance seed of its episodes; ``shared:<cache key>`` for a
    run from before each seed had its own episodes, which recorded none (all its seeds shared one)."""
    experience = results.get("experience") or {}
    if "seed_start" in experience:
        return str(experience["seed_start"])
    return f"shared:{Path(str(experience.get('cache', '?'))).name}"


def spent(o: Outcome, unit: str) -> float:
    """What a search spent in ``unit``; on success the least it needed."""
    if unit == "seconds":
        return o.seconds
    if o.success:
        return float(o.needed[unit])
    return float(o.sampled_actions if unit == "samples" else o.checks)


def common_budget(a: Sequence[Outcome], b: Sequence[Outcome], unit: str) -> float:
    """The equal budget in ``unit``: the smaller of the two samplers' median spending over their
    failed searches (over all their searches when none failed)."""

    def typical(outcomes: Sequence[Outcome]) -> float:
        failed = [spent(o, unit) for o in outcomes if not o.success]
        return float(np.median(failed if failed else [spent(o, unit) for o in outcomes]))

    return min(typical(a), typical(b))


def solved_within(outcomes: Sequence[Outcome], unit: str, budget: float | None) -> np.ndarray:
    """Per search, 1 if it succeeded within ``budget`` in ``unit`` (None: as evaluated)."""
    return np.array([o.success and (budget is None or spent(o, unit) <= budget) for o in outcomes], float)


def mcnemar_p(wins: int, losses: int) -> float:
    """The exact two-sided McNemar test: the discordant pairs against a fair coin."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class PairedRun:
    """One learned run's searches paired with uniform's, at one equal budget."""

    domain: str
    sampler: str
    episodes: int | None
    dataset: str
    unit: str
    budget: float | None  # the equal budget in ``unit`` (None for samples: as evaluated)
    learned: np.ndarray  # per pair, 1 if the learned sampler solved it
    uniform: np.ndarray
    folder: Path

    @property
    def pairs(self) -> int:
        return len(self.learned)

    @property
    def rate(self) -> float:
        return float(self.learned.mean())

    @property
    def uniform_rate(self) -> float:
        return float(self.uniform.mean())

    @property
    def wins(self) -> int:
        return int(((self.learned == 1) & (self.uniform == 0)).sum())

    @property
    def losses(self) -> int:
        return int(((self.learned == 0) & (self.uniform == 1)).sum())

    def row(self, commit: str | None, run: str) -> dict[str, Any]:
        """The run's CSV row; ``run`` names its folder (``gandi.report.sweep_results.run_name``)."""
        return {
            "domain": self.domain,
            "sampler": self.sampler,
            "episodes": self.episodes,
            "dataset": self.dataset,
            "unit": self.unit,
            "budget": None if self.budget is None else round(self.budget, 6),
            "pairs": self.pairs,
            "success_rate": round(self.rate, 4),
            "uniform_rate": round(self.uniform_rate, 4),
            "difference": round(self.rate - self.uniform_rate, 4),
            "wins": self.wins,
            "losses": self.losses,
            "mcnemar_p": round(mcnemar_p(self.wins, self.losses), 4),
            "commit": commit,
            "run": run,
        }


RUN_COLUMNS = (
    "domain",
    "sampler",
    "episodes",
    "dataset",
    "unit",
    "budget",
    "pairs",
    "success_rate",
    "uniform_rate",
    "difference",
    "wins",
    "losses",
    "mcnemar_p",
    "commit",
    "run",
)


def paired_runs(folder: Path, results: dict[str, Any], variant: str = "") -> list[PairedRun]:
    """A learned run's pairs in each unit; none for a uniform run, one without trials.csv, or
    one evaluated without uniform beside it. ``variant`` (the sweep's own keys, e.g.
    ``model.target_ess=0.9``) follows the sampler's name."""
    path = folder / TRIALS_FILE
    if results["model"] == UNIFORM or not path.is_file():
        return []
    rows = read_outcomes(path)
    learned = [o for o in rows if o.sampler == results["model"]]
    return _paired(folder, results, variant, learned, [o for o in rows if o.sampler == UNIFORM])


def paired_against(
    folder: Path, results: dict[str, Any], variant: str, baseline_folder: Path, baseline_results: dict[str, Any]
) -> list[PairedRun]:
    """A learned run's pairs against another learned run's searches of the same instances with
    the same planner streams (``gandi-report --against``): the baseline's rate takes the place of
    uniform's. None where either run lacks trials.csv."""
    paths = folder / TRIALS_FILE, baseline_folder / TRIALS_FILE
    if not all(p.is_file() for p in paths):
        return []
    learned = [o for o in read_outcomes(paths[0]) if o.sampler == results["model"]]
    baseline = [o for o in read_outcomes(paths[1]) if o.sampler == baseline_results["model"]]
    return _paired(folder, results, variant, learned, baseline)


def _paired(
    folder: Path, results: dict[str, Any], variant: str, learned: Sequence[Outcome], baseline: Sequence[Outcome]
) -> list[PairedRun]:
    """The searches of ``learned`` and ``baseline`` paired by instance and planner stream, in each unit."""
    by_key = {o.pair_key: o for o in learned}, {o.pair_key: o for o in baseline}
    keys = sorted(by_key[0].keys() & by_key[1].keys())
    if not keys:  # evaluated without the baseline beside it (eval.compare_uniform=false)
        return []
    a, b = [by_key[0][k] for k in keys], [by_key[1][k] for k in keys]
    out = []
    for unit in UNITS:
        budget = None if unit == "samples" else common_budget(a, b, unit)
        out.append(
            PairedRun(
                results["domain"],
                f"{sampler_label(results)} {variant}".strip(),
                results.get("episodes"),
                dataset_label(results),
                unit,
                budget,
                solved_within(a, unit, budget),
                solved_within(b, unit, budget),
                folder,
            )
        )
    return out


def bootstrap_difference(runs: Sequence[PairedRun], draws: int = BOOTSTRAP_DRAWS) -> tuple[float, float, float]:
    """The mean over datasets of the paired difference (learned − uniform) and its 95% interval:
    datasets resampled with replacement, then each one's pairs."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    diffs = [r.learned - r.uniform for r in runs]
    inner = np.stack([d[rng.integers(len(d), size=(draws, len(d)))].mean(axis=1) for d in diffs])  # (datasets, draws)
    picked = rng.integers(len(runs), size=(draws, len(runs)))
    means = inner[picked, np.arange(draws)[:, None]].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return float(np.mean([d.mean() for d in diffs])), float(low), float(high)


@dataclass(frozen=True)
class PairedCell:
    """The runs of one (domain, sampler, episodes, unit): one per dataset."""

    runs: tuple[PairedRun, ...]

    @property
    def key(self) -> tuple[str, str, int | None, str]:
        r = self.runs[0]
        return r.domain, r.sampler, r.episodes, r.unit

    def row(self) -> dict[str, Any]:
        rates = [r.rate for r in self.runs]
        uniform = [r.uniform_rate for r in self.runs]
        ratios = [r.rate / u if u > 0 else math.inf for r, u in zip(self.runs, uniform)]
        diff, low, high = bootstrap_difference(self.runs)
        domain, sampler, episodes, unit = self.key
        return {
            "domain": domain,
            "sampler": sampler,
            "episodes": episodes,
            "unit": unit,
            "datasets": len({r.dataset for r in self.runs}),
            "runs": len(self.runs),
            "pairs": sum(r.pairs for r in self.runs),
            "mean_rate": round(float(np.mean(rates)), 4),
            "mean_uniform": round(float(np.mean(uniform)), 4),
            "difference": round(diff, 4),
            "difference_low": round(low, 4),
            "difference_high": round(high, 4),
            "median_ratio": round(float(np.median(ratios)), 3),
            "min_ratio": round(float(min(ratios)), 3),
            "rates": " ".join(f"{x:.2f}" for x in rates),
            "uniform_rates": " ".join(f"{x:.2f}" for x in uniform),
            "mcnemar_p": " ".join(f"{mcnemar_p(r.wins, r.losses):.3g}" for r in self.runs),
            "dataset_ids": " ".join(r.dataset for r in self.runs),
        }


PAIRED_COLUMNS = (
    "domain",
    "sampler",
    "episodes",
    "unit",
    "datasets",
    "runs",
    "pairs",
    "mean_rate",
    "mean_uniform",
    "difference",
    "difference_low",
    "difference_high",
    "median_ratio",
    "min_ratio",
    "rates",
    "uniform_rates",
    "mcnemar_p",
    "dataset_ids",
)


def paired_cells(runs: Sequence[PairedRun]) -> list[PairedCell]:
    """The runs grouped by (domain, sampler, episodes, unit), each cell's runs by dataset."""
    groups: dict[tuple[str, str, int | None, str], list[PairedRun]] = {}
    for r in runs:
        groups.setdefault((r.domain, r.sampler, r.episodes, r.unit), []).append(r)
    order = {u: i for i, u in enumerate(UNITS)}
    keys = sorted(groups, key=lambda k: (k[0], k[1], -1 if k[2] is None else k[2], order[k[3]]))
    return [PairedCell(tuple(sorted(groups[k], key=lambda r: r.dataset))) for k in keys]


def paired_table(rows: Sequence[dict[str, Any]], baseline: str = UNIFORM) -> str:
    """The cells as text: a line per (domain, sampler, episodes), its three budgets side by side."""
    lines = [
        f"paired against {baseline} on the same instances and planner streams; mean over datasets "
        "(each dataset's rate), difference [95% paired bootstrap], median ratio"
    ]
    header = ("domain", "sampler", "episodes", "datasets", *UNITS)
    table: list[tuple[str, ...]] = [header]
    cells: dict[tuple[Any, ...], dict[str, str]] = {}
    for r in rows:
        text = (
            f"{r['mean_rate']:.2f} ({r['rates']}) vs {r['mean_uniform']:.2f}: "
            f"{r['difference']:+.2f} [{r['difference_low']:+.2f}, {r['difference_high']:+.2f}] {r['median_ratio']:.2f}x"
        )
        cells.setdefault((r["domain"], r["sampler"], r["episodes"], r["datasets"]), {})[r["unit"]] = text
    for (domain, sampler, episodes, datasets), by_unit in cells.items():
        table.append((domain, sampler, str(episodes), str(datasets), *(by_unit.get(u, "") for u in UNITS)))
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in table]
    return "\n".join(lines) + "\n"


def pooled_curves(
    jobs: Sequence[tuple[Path, dict[str, Any]]], episodes: int | None
) -> list[tuple[str, dict[str, Any]]]:
    """(sampler, success_by_budget) over every search of the learned runs at ``episodes`` (all
    when None), each sampler's runs pooled, and uniform pooled over the same runs' paired searches."""
    pooled: dict[str, list[Outcome]] = {}
    budget: dict[str, Any] | None = None
    for folder, results in jobs:
        path = folder / TRIALS_FILE
        if results["model"] == UNIFORM or not path.is_file():
            continue
        if episodes is not None and results.get("episodes") != episodes:
            continue
        budget = budget or results.get("budget")
        for o in read_outcomes(path):
            label = sampler_label(results) if o.sampler == results["model"] else f"{UNIFORM} (paired)"
            pooled.setdefault(label, []).append(o)
    if budget is None:
        return []
    limits = Budget(**budget)
    return [(label, success_by_budget(outcomes, limits)) for label, outcomes in pooled.items()]

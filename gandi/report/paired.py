"""Learned samplers against uniform in pairs: the same instances, the same planner streams.

A learned run evaluates its sampler and the uniform sampler on the same held-out instances
with the same planner streams, each pair back to back (``eval.compare_uniform``), and keeps
every search in trials.csv (``gandi.plan.outcomes``). A replicate is a dataset (the run's own
episodes, named by the first instance seed they were collected from) and a net trained on it.
Per cell (domain, sampler, episodes) this module gives each dataset's rates and their paired
difference, and over the datasets the mean difference with a 95% interval clustered by instance
(``gandi.core.clustered``: datasets and instances resampled crossed, an instance's planner
streams kept together), and the verdict the interval allows (``verdict``).

Rates are given at four equal budgets, in samples, arm checks, CPU seconds (``seconds``) and
wall-clock seconds (``wall_seconds``). A search counts as solved within budget B when it
succeeded having spent at most B. B is set so that every search's outcome within B is observed
(``equal_budget``):
- ``direct``: both samplers searched under that unit's own budget, which is B;
- ``least_failed``: B is the least that any failed search of either sampler spent in that unit
  before another budget stopped it, so no failed search stopped short of B;
- ``none_failed``: no search failed short of its end (an empty queue fails at every budget).

A search that failed having spent less than B, stopped by another budget, is censored: its
outcome within B is unknown. Each row says how many were (``censored_share``); by the rules
above it is 0, and files written before searches recorded what stopped them may not reach it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.clustered import crossed_interval
from gandi.plan.anytime import UNITS, budget_limit, spent, success_by_budget
from gandi.plan.outcomes import TRIALS_FILE, Outcome, read_outcomes
from gandi.plan.search import Budget

UNIFORM = "uniform"
LEVEL_MARGIN = 0.05  # "level": the whole interval within this of 0
WALL_CLOCK = {"clock": "wall"}  # results.json budgets from before the clock key timed on the wall clock


def sampler_label(results: dict[str, Any]) -> str:
    """A run's sampler as the report names it: the model with its family when not the paper's
    GAN (``gandi-replay``), and the context when not the paper's ω (``sir/state``)."""
    family, context = results.get("family"), results.get("context")
    model = results["model"] if family in (None, "gan") else f"{results['model']}-{family}"
    return model if context in (None, "omega") else f"{model}/{context}"


def dataset_label(results: dict[str, Any]) -> str:
    """The run's dataset: the first instance seed of its episodes; ``shared:<cache key>`` for a
    run from before each seed had its own episodes, which recorded none (all its seeds shared one)."""
    experience = results.get("experience") or {}
    if "seed_start" in experience:
        return str(experience["seed_start"])
    return f"shared:{Path(str(experience.get('cache', '?'))).name}"


def run_budget(results: dict[str, Any]) -> Budget | None:
    """The budget a run's searches ran under (``results.json``'s), or None where it has none."""
    budget = results.get("budget")
    return None if budget is None else Budget(**{**WALL_CLOCK, **budget})


@dataclass(frozen=True)
class EqualBudget:
    """The equal budget of a pair of samplers in one unit, the rule that set it, and the share
    of their searches whose outcome within it is unknown (``censored_share``)."""

    value: float
    rule: str  # "direct" | "least_failed" | "none_failed"
    censored_share: float


def cut_short(o: Outcome) -> bool:
    """Whether ``o`` failed because a budget stopped it (an empty queue fails at any budget)."""
    return not o.success and o.stop != "empty_queue"


def stopped_short(o: Outcome, unit: str, budget: float) -> bool:
    """Whether ``o`` failed having spent less than ``budget`` in ``unit``, stopped by another
    budget, so that its outcome within ``budget`` is unknown."""
    return cut_short(o) and spent(o, unit) < budget


def equal_budget(
    a: Sequence[Outcome], b: Sequence[Outcome], unit: str, limits: tuple[Budget | None, Budget | None]
) -> EqualBudget:
    """The budget in ``unit`` at which both samplers' outcomes are observed (the module's rules)."""
    own = [None if limit is None else budget_limit(limit, unit) for limit in limits]
    if own[0] is not None and own[0] == own[1]:
        value, rule = float(own[0]), "direct"
    else:
        failed = [spent(o, unit) for o in (*a, *b) if cut_short(o)]
        value, rule = (
            (min(failed), "least_failed") if failed else (max(spent(o, unit) for o in (*a, *b)), "none_failed")
        )
    censored = sum(stopped_short(o, unit, value) for o in (*a, *b)) / (len(a) + len(b))
    return EqualBudget(float(value), rule, censored)


def solved_within(outcomes: Sequence[Outcome], unit: str, budget: float) -> np.ndarray:
    """Per search, 1 if it succeeded having spent at most ``budget`` in ``unit``."""
    return np.array([o.success and spent(o, unit) <= budget for o in outcomes], float)


def verdict(low: float, high: float, censored_share: float) -> str:
    """The word a paired interval allows: "ahead" or "behind" when it excludes 0, "level" when
    it lies within ±``LEVEL_MARGIN``, else "unresolved"; "censored" when some outcome within the
    budget is unknown."""
    if censored_share > 0:
        return "censored"
    if low > 0:
        return "ahead"
    if high < 0:
        return "behind"
    if -LEVEL_MARGIN <= low and high <= LEVEL_MARGIN:
        return "level"
    return "unresolved"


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
    budget: EqualBudget
    learned: np.ndarray  # per pair, 1 if the learned sampler solved it within the budget
    uniform: np.ndarray
    folder: Path
    instances: np.ndarray  # per pair, its instance seed
    streams: np.ndarray  # per pair, its planner stream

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

    def row(self, provenance: dict[str, Any], run: str) -> dict[str, Any]:
        """The run's CSV row; ``provenance`` is its results.json's, ``run`` its id
        (``gandi.report.run_files.run_id``)."""
        return {
            "domain": self.domain,
            "sampler": self.sampler,
            "episodes": self.episodes,
            "dataset": self.dataset,
            "unit": self.unit,
            "budget": round(self.budget.value, 6),
            "budget_rule": self.budget.rule,
            "censored_share": round(self.budget.censored_share, 4),
            "pairs": self.pairs,
            "success_rate": round(self.rate, 4),
            "uniform_rate": round(self.uniform_rate, 4),
            "difference": round(self.rate - self.uniform_rate, 4),
            "wins": self.wins,
            "losses": self.losses,
            "mcnemar_p": round(mcnemar_p(self.wins, self.losses), 4),
            **provenance_columns(provenance),
            "run": run,
        }


def provenance_columns(provenance: dict[str, Any]) -> dict[str, Any]:
    """What a CSV row keeps of a run's provenance (``gandi.run.provenance``): the commit it was
    launched at, whether its tree was dirty, its CPU, and the rule commit it was run under."""
    return {key: provenance.get(key) for key in PROVENANCE_COLUMNS}


PROVENANCE_COLUMNS = ("commit", "dirty", "cpu", "rule_commit")


RUN_COLUMNS = (
    "domain",
    "sampler",
    "episodes",
    "dataset",
    "unit",
    "budget",
    "budget_rule",
    "censored_share",
    "pairs",
    "success_rate",
    "uniform_rate",
    "difference",
    "wins",
    "losses",
    "mcnemar_p",
    *PROVENANCE_COLUMNS,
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
    uniform = [o for o in rows if o.sampler == UNIFORM]
    return _paired(folder, results, variant, learned, uniform, (run_budget(results), run_budget(results)))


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
    limits = run_budget(results), run_budget(baseline_results)
    return _paired(folder, results, variant, learned, baseline, limits)


def _paired(
    folder: Path,
    results: dict[str, Any],
    variant: str,
    learned: Sequence[Outcome],
    baseline: Sequence[Outcome],
    limits: tuple[Budget | None, Budget | None],
) -> list[PairedRun]:
    """The searches of ``learned`` and ``baseline`` paired by instance and planner stream, in each
    unit their outcomes allow (CPU seconds only where both recorded them)."""
    by_key = {o.pair_key: o for o in learned}, {o.pair_key: o for o in baseline}
    keys = sorted(by_key[0].keys() & by_key[1].keys())
    if not keys:  # evaluated without the baseline beside it (eval.compare_uniform=false)
        return []
    a, b = [by_key[0][k] for k in keys], [by_key[1][k] for k in keys]
    timed_on_cpu = all(o.cpu_seconds is not None for o in (*a, *b))
    out = []
    for unit in UNITS:
        if unit == "seconds" and not timed_on_cpu:
            continue
        budget = equal_budget(a, b, unit, limits)
        out.append(
            PairedRun(
                results["domain"],
                f"{sampler_label(results)} {variant}".strip(),
                results.get("episodes"),
                dataset_label(results),
                unit,
                budget,
                solved_within(a, unit, budget.value),
                solved_within(b, unit, budget.value),
                folder,
                np.array([o.instance for o in a]),
                np.array([o.repeat for o in a]),
            )
        )
    return out


def paired_differences(runs: Sequence[PairedRun]) -> np.ndarray:
    """The runs' paired differences (learned − uniform) as (run, instance, planner stream), NaN
    where a run lacks that search."""
    instances = np.unique(np.concatenate([r.instances for r in runs]))
    streams = np.unique(np.concatenate([r.streams for r in runs]))
    out = np.full((len(runs), len(instances), len(streams)), np.nan)
    for d, r in enumerate(runs):
        out[d, np.searchsorted(instances, r.instances), np.searchsorted(streams, r.streams)] = r.learned - r.uniform
    return out


def clustered_difference(runs: Sequence[PairedRun]) -> tuple[float, float, float, str]:
    """The mean paired difference over the runs and its 95% interval clustered by instance
    (``gandi.core.clustered``), with the method's name."""
    return crossed_interval(paired_differences(runs))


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
        diff, low, high, interval = clustered_difference(self.runs)
        censored = max(r.budget.censored_share for r in self.runs)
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
            "interval": interval,
            "censored_share": round(censored, 4),
            "verdict": verdict(low, high, censored),
            "budget_rule": " ".join(sorted({r.budget.rule for r in self.runs})),  # each dataset's, once
            "budget": " ".join(f"{r.budget.value:.6g}" for r in self.runs),  # each dataset's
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
    "interval",
    "censored_share",
    "verdict",
    "budget_rule",
    "budget",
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
        "(each dataset's rate), difference [95% interval clustered by instance], median ratio, verdict"
    ]
    header = ("domain", "sampler", "episodes", "datasets", *UNITS)
    table: list[tuple[str, ...]] = [header]
    cells: dict[tuple[Any, ...], dict[str, str]] = {}
    for r in rows:
        text = (
            f"{r['mean_rate']:.2f} ({r['rates']}) vs {r['mean_uniform']:.2f}: "
            f"{r['difference']:+.2f} [{r['difference_low']:+.2f}, {r['difference_high']:+.2f}] "
            f"{r['median_ratio']:.2f}x {r['verdict']}"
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
    budget: Budget | None = None
    for folder, results in jobs:
        path = folder / TRIALS_FILE
        if results["model"] == UNIFORM or not path.is_file():
            continue
        if episodes is not None and results.get("episodes") != episodes:
            continue
        budget = budget or run_budget(results)
        for o in read_outcomes(path):
            label = sampler_label(results) if o.sampler == results["model"] else f"{UNIFORM} (paired)"
            pooled.setdefault(label, []).append(o)
    if budget is None:
        return []
    return [(label, success_by_budget(outcomes, budget)) for label, outcomes in pooled.items()]

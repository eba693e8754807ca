"""Report on a Hydra multirun: ``python -m gandi.report <multirun folder>``. A sweep of the toy
gets the toy's report instead (``gandi.report.toy_report``); a planning domain's is this:

Gathers every job's results.json, names the jobs that failed or never ran (against the
cartesian product of the sweep in multirun.yaml), and writes into ``--out`` (default: the
multirun folder):

    missing_jobs.txt   the failed (folder without results.json) and absent jobs, by overrides
    results.csv        one row per finished job
    summary.txt        model x episodes -> success rate [95% CI]
    selection.txt      how well the chosen epoch's selection score ranks the jobs as the
                       held-out rate does (Spearman), overall and per model
    success_rate.png   success rate against training episodes per model, 95% CI bands
    anytime.png        success against sampled actions, arm checks and seconds, one curve per
                       job at one episode count (``--episodes``, default the most) and the
                       untrained samplers' jobs
    samples.png        GAN and GANDI samples for one instance (an episode of the experience
                       cache, at its root context) over its on-target actions, drawn over the
                       domain's scene (bins, obstacles, target, unreachable region)

``python -m gandi.report --markdown PAGE...`` instead regenerates the results tables marked in
markdown pages from the CSVs they name (``gandi.report.markdown``; ``--check`` only names the
stale pages).
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import MaxNLocator

from gandi.config.declarations import declaration_of
from gandi.core.declare import Role
from gandi.core.io import atomic_write, atomic_write_text
from gandi.core.plots import plt
from gandi.learn.models import MODELS
from gandi.plan.outcomes import TRIALS_FILE
from gandi.report.anytime_figure import anytime_figure
from gandi.report.markdown import MarkdownError, refresh_pages
from gandi.report.paired import (
    PAIRED_COLUMNS,
    RUN_COLUMNS,
    dataset_label,
    paired_against,
    paired_cells,
    paired_runs,
    paired_table,
    pooled_curves,
    sampler_label,
)
from gandi.report.run_files import keep_run, run_id
from gandi.report.sample_figure import pick_sample_job, samples_figure
from gandi.report.selection_noise import selection_text
from gandi.report.sweep_results import (
    EPISODE_FREE_MODELS,
    REQUIRED_KEYS,
    FinishedJob,
    ReportError,
    csv_text,
    gather_folders,
    missing_report,
    run_name,
)
from gandi.report.toy_report import is_toy, write_toy_report

MODEL_ORDER = tuple(MODELS)  # the registry's order; models it does not know come after, by name
MODEL_COLOURS = {name: spec.colour for name, spec in MODELS.items()}
SAMPLE_MODELS = tuple(name for name, spec in MODELS.items() if spec.in_sample_figure)
CSV_COLUMNS = (*REQUIRED_KEYS, "chosen_epoch", "job")


@dataclass(frozen=True)
class Point:
    """One (model, episodes) point: the mean over its jobs, the band over their CIs."""

    model: str
    episodes: int | None  # None for models whose result does not depend on episodes
    mean: float
    low: float
    high: float
    n_seeds: int


@dataclass(frozen=True)
class Curve:
    model: str
    x: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    max_seeds: int


# ---------------------------------------------------------------- table and curves


def model_rank(model: str) -> tuple[int, str]:
    return (MODEL_ORDER.index(model), "") if model in MODEL_ORDER else (len(MODEL_ORDER), model)


def episodes_rank(episodes: int | None) -> int:
    return -1 if episodes is None else int(episodes)


def csv_rows(jobs: Sequence[FinishedJob]) -> list[dict[str, Any]]:
    """One row per finished job, sorted by model (the paper's order), episodes, seed."""
    rows = [
        {
            **{k: job.results[k] for k in REQUIRED_KEYS},
            "chosen_epoch": job.results.get("chosen_epoch"),
            "job": run_name(job.folder),
        }
        for job in jobs
    ]
    return sorted(rows, key=lambda r: (model_rank(r["model"]), episodes_rank(r["episodes"]), r["seed"], r["job"]))


def aggregate(rows: Sequence[dict[str, Any]]) -> list[Point]:
    """Per (model, episodes): mean success rate over seeds, band from the lowest ci95_low to the
    highest ci95_high; episode-free models pool all their jobs into one point."""
    groups: dict[tuple[str, int | None], list[dict[str, Any]]] = {}
    for r in rows:
        episodes = None if r["model"] in EPISODE_FREE_MODELS else int(r["episodes"])
        groups.setdefault((r["model"], episodes), []).append(r)
    points = [
        Point(
            model,
            episodes,
            float(np.mean([r["success_rate"] for r in g])),
            min(r["ci95_low"] for r in g),
            max(r["ci95_high"] for r in g),
            len({r["seed"] for r in g}),
        )
        for (model, episodes), g in groups.items()
    ]
    return sorted(points, key=lambda p: (model_rank(p.model), episodes_rank(p.episodes)))


def episode_range(points: Sequence[Point]) -> tuple[float, float]:
    """The x range of the figure: the learned models' episodes (or [0, 1] when there are none)."""
    xs = [p.episodes for p in points if p.episodes is not None]
    if not xs:
        return 0.0, 1.0
    low, high = min(xs), max(xs)
    return (low - 1.0, high + 1.0) if low == high else (float(low), float(high))


def success_curves(points: Sequence[Point]) -> list[Curve]:
    """Plot data per model; an episode-free point becomes a flat line across the episode range."""
    x_range = np.array(episode_range(points))
    curves = []
    for model, group in itertools.groupby(points, key=lambda p: p.model):
        g = list(group)
        if g[0].episodes is None:
            p = g[0]  # aggregate() leaves one point for an episode-free model
            curves.append(Curve(model, x_range, np.full(2, p.mean), np.full(2, p.low), np.full(2, p.high), p.n_seeds))
        else:
            curves.append(
                Curve(
                    model,
                    np.array([p.episodes for p in g], float),
                    np.array([p.mean for p in g]),
                    np.array([p.low for p in g]),
                    np.array([p.high for p in g]),
                    max(p.n_seeds for p in g),
                )
            )
    return curves


def success_figure(curves: Sequence[Curve], domain: str):
    """Success rate against training episodes, one colour per model, 95% CI shaded."""
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    fallback = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"][4:])
    for c in curves:
        colour = MODEL_COLOURS.get(c.model) or next(fallback, "black")
        label = c.model if c.max_seeds == 1 else f"{c.model} (mean of {c.max_seeds} seeds)"
        flat = c.model in EPISODE_FREE_MODELS
        ax.plot(
            c.x,
            c.mean,
            color=colour,
            label=label,
            linestyle="--" if flat else "-",
            marker=None if flat else "o",
            markersize=4,
        )
        ax.fill_between(c.x, c.low, c.high, color=colour, alpha=0.2, linewidth=0)
        if len(c.x) == 1:  # a band of zero width does not show
            ax.errorbar(c.x, c.mean, yerr=[c.mean - c.low, c.high - c.mean], color=colour, capsize=3, linewidth=1)
    ax.set_ylim(0.0, 1.0)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("number of training episodes")
    ax.set_ylabel("success rate")
    title = f"{domain}: success rate, 95% CI"
    if any(c.max_seeds > 1 for c in curves):
        title += "\n(several seeds: mean; band from lowest to highest CI bound)"
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def summary_table(points: Sequence[Point]) -> str:
    """model x episodes -> mean success rate [band]; '-' is the column of episode-free models."""
    columns: list[int | None] = sorted({p.episodes for p in points}, key=episodes_rank)
    cell = {(p.model, p.episodes): f"{p.mean:.2f} [{p.low:.2f}, {p.high:.2f}]" for p in points}
    models = list(dict.fromkeys(p.model for p in points))
    header = ["model \\ episodes", *("-" if e is None else str(e) for e in columns)]
    body = [[m, *(cell.get((m, e), "") for e in columns)] for m in models]
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in [header, *body]) + "\n"


# ---------------------------------------------------------------- writing


def save_figure(fig, path: Path) -> Path:
    try:
        return atomic_write(path, lambda f: fig.savefig(f, format="png"))
    finally:
        plt.close(fig)


def sample_jobs(
    jobs: Sequence[FinishedJob], episodes: int | None, say: Callable[[str], None]
) -> dict[str, FinishedJob]:
    """The gan and gandi jobs to sample from, by model; a note for each one that is not usable.
    They share one context (the figure draws one episode's): the paper's ω where jobs have it."""
    contexts = [j.results.get("context") for j in jobs if j.results["model"] in SAMPLE_MODELS]
    shared = next((c for c in contexts if c in (None, "omega")), contexts[0] if contexts else None)
    jobs = [j for j in jobs if j.results.get("context") == shared]
    picked = {}
    for model in SAMPLE_MODELS:
        job = pick_sample_job(jobs, model, episodes)
        if job is None:
            say(
                f"samples.png: no finished model={model} job"
                + ("" if episodes is None else f" with episodes={episodes}")
            )
        elif job.results.get("chosen_epoch") is None:
            say(f"samples.png: {job.folder / 'results.json'} has no chosen_epoch; model={model} left out")
        else:
            picked[model] = job
    return picked


def anytime_episodes(jobs: Sequence[FinishedJob], episodes: int | None) -> int | None:
    """The episode count anytime.png shows: ``episodes``, or the most any trained job has."""
    counts = [j.results["episodes"] for j in jobs if j.results["model"] not in EPISODE_FREE_MODELS]
    return episodes if episodes is not None or not counts else max(counts)


def anytime_curves(
    jobs: Sequence[FinishedJob], episodes: int | None, say: Callable[[str], None]
) -> list[tuple[str, dict[str, Any]]]:
    """(model, success_by_budget) of the jobs at ``anytime_episodes`` and the untrained ones, by model."""
    shown = anytime_episodes(jobs, episodes)
    picked = [j for j in jobs if j.results["model"] in EPISODE_FREE_MODELS or j.results["episodes"] == shown]
    curves = [(j.results["model"], j.results["success_by_budget"]) for j in picked if "success_by_budget" in j.results]
    if len(curves) < len(picked):
        say(f"anytime.png: {len(picked) - len(curves)} job(s) predate success_by_budget; left out")
    return sorted(curves, key=lambda c: model_rank(c[0]))


def variant_keys(jobs: Sequence[FinishedJob]) -> list[str]:
    """The sampler options any of ``jobs`` sets (``model.*`` overrides, and the domain's keys of
    the sampler's role, such as ``domain.base_proposal``): what tells one sampler's variants
    apart in a report, also when a folder holds one variant only, so that its rows keep their
    name when joined with other folders' (``gandi-report DIR... --out``)."""
    return sorted({k for j in jobs for k in j.overrides if is_sampler_option(k)})


NAMED_BY_THE_LABEL = frozenset({"model.family"})  # sampler_label names it (gandi-replay)


def is_sampler_option(key: str) -> bool:
    if key in NAMED_BY_THE_LABEL:
        return False
    if key.startswith("model."):
        return True
    declared = declaration_of(key) if key.startswith("domain.") else None
    return declared is not None and declared.role is Role.SAMPLER


def write_paired(
    jobs: Sequence[FinishedJob], out: Path, say: Callable[[str], None], against: str | None = None
) -> list[Path]:
    """paired.csv, paired_runs.csv and paired.txt: each learned sampler against uniform on the
    same searches, by dataset and over datasets (``gandi.report.paired``), a sampler's variants
    told apart by their ``variant_keys``; nothing when no run kept trials.csv. With ``against``
    (a sampler as the report names it, variant included), each other learned sampler against that
    one's run on the same dataset instead, into against.csv, against_runs.csv and against.txt."""
    keys = variant_keys(jobs)

    def variant(job: FinishedJob) -> str:
        return " ".join(f"{k}={job.overrides[k]}" for k in keys if k in job.overrides)

    def label(job: FinishedJob) -> str:
        return f"{sampler_label(job.results)} {variant(job)}".strip()

    if against is None:
        pairs = [(pair, job) for job in jobs for pair in paired_runs(job.folder, job.results, variant(job))]
    else:
        cell = lambda j: (j.results["domain"], j.results.get("episodes"), dataset_label(j.results))  # noqa: E731
        baselines = {cell(j): j for j in jobs if label(j) == against}
        if not baselines:
            raise ReportError(f"--against: no finished run of {against!r} among {sorted({label(j) for j in jobs})}")
        pairs = []
        for job in jobs:
            base = baselines.get(cell(job))
            if job.results["model"] != "uniform" and label(job) != against and base is not None:
                found = paired_against(job.folder, job.results, variant(job), base.folder, base.results)
                pairs += [(pair, job) for pair in found]
    without = [j for j in jobs if j.results["model"] != "uniform" and not (j.folder / TRIALS_FILE).is_file()]
    if without:
        say(f"paired.csv: {len(without)} learned run(s) predate trials.csv; left out")
    if not pairs:
        return []
    rows = [cell.row() for cell in paired_cells([pair for pair, _ in pairs])]
    per_run = [pair.row(job.results.get("provenance") or {}, run_id(job.folder, job.results)) for pair, job in pairs]
    table = paired_table(rows, against or "uniform")
    say(table)
    stem = "paired" if against is None else "against"
    return [
        atomic_write_text(out / f"{stem}.csv", csv_text(rows, PAIRED_COLUMNS)),
        atomic_write_text(out / f"{stem}_runs.csv", csv_text(per_run, RUN_COLUMNS)),
        atomic_write_text(out / f"{stem}.txt", table),
    ]


def write_report(
    sweep_dir: str | Path | Sequence[str | Path],
    out: str | Path | None = None,
    episodes: int | None = None,
    n_obj: int = 5,
    say: Callable[[str], None] = print,
    episode_seed: int | None = None,
    against: str | None = None,
    keep_runs: Path | None = None,
) -> list[Path]:
    """Write the report files into ``out`` (default: the multirun folder) and return their paths;
    the missing jobs, the summary table and notes on skipped parts go to ``say`` as they come.
    Several folders (sweeps or runs) make one report across them. With ``keep_runs``, every
    finished run's cited files are kept there too (``gandi.report.run_files``)."""
    sweep = gather_folders([sweep_dir] if isinstance(sweep_dir, (str, Path)) else list(sweep_dir))
    out = Path(out) if out is not None else sweep.folder
    if keep_runs is not None:
        kept = [keep_run(job.folder, job.results, keep_runs) for job in sweep.finished]
        say(f"kept {len(kept)} run(s) under {keep_runs}")
    missing = missing_report(sweep)
    say(missing)
    written = [atomic_write_text(out / "missing_jobs.txt", missing)]
    toy = {is_toy(job.results) for job in sweep.finished}
    if toy == {True}:
        return written + write_toy_report(sweep, out, model_rank, MODEL_COLOURS, say, save_figure)
    if len(toy) > 1:
        raise ReportError(f"{sweep.folder}: holds toy and planning runs; report them as separate sweeps")
    rows = csv_rows(sweep.finished)
    written.append(atomic_write_text(out / "results.csv", csv_text(rows, CSV_COLUMNS)))
    if not rows:
        say("no finished jobs: no summary table or figures")
        return written
    points = aggregate(rows)
    table = summary_table(points)
    say(table)
    written.append(atomic_write_text(out / "summary.txt", table))
    written += write_paired(sweep.finished, out, say)
    if against is not None:
        written += write_paired(sweep.finished, out, say, against)
    selection = selection_text([job.results for job in sweep.finished])
    say(selection)
    written.append(atomic_write_text(out / "selection.txt", selection))
    domains = "/".join(sorted({r["domain"] for r in rows}))
    written.append(save_figure(success_figure(success_curves(points), domains), out / "success_rate.png"))
    anytime = anytime_curves(sweep.finished, episodes, say)
    if anytime:
        title = f"{domains}: success against cost, {anytime_episodes(sweep.finished, episodes)} episodes"
        written.append(save_figure(anytime_figure(anytime, MODEL_COLOURS, title), out / "anytime.png"))
    shown = anytime_episodes(sweep.finished, episodes)
    pooled = pooled_curves([(j.folder, j.results) for j in sweep.finished], shown)
    if pooled:
        colours = {label: MODEL_COLOURS.get(label.split("/")[0].split(" ")[0], "0.2") for label, _ in pooled}
        title = f"{domains}: every paired search pooled, {shown} episodes"
        written.append(save_figure(anytime_figure(pooled, colours, title), out / "anytime_pooled.png"))
    jobs = sample_jobs(sweep.finished, episodes, say)
    if jobs:
        domain = next(iter(jobs.values())).results["domain"]
        for model, job in list(jobs.items()):
            if job.results["domain"] != domain:
                say(f"samples.png: {job.folder.name} is on domain {job.results['domain']}, not {domain}; left out")
                del jobs[model]
        written.append(save_figure(samples_figure(jobs, n_obj, episode_seed), out / "samples.png"))
    else:
        say("samples.png skipped: no gan or gandi job to sample from")
    return written


def refresh_markdown(pages: Sequence[Path], check: bool) -> int:
    """``--markdown``: regenerate the pages' tables (CSV paths relative to the working folder)."""
    try:
        stale = refresh_pages(pages, Path.cwd(), check)
    except (MarkdownError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    verb = "stale" if check else "rewrote"
    print("\n".join(f"{verb}: {p}" for p in stale) or "every table is current")
    return 1 if check and stale else 0

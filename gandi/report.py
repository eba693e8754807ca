"""Report on a Hydra multirun of a planning domain: ``python -m gandi.report <multirun folder>``.

Gathers every job's results.json, names the jobs that failed or never ran (against the
cartesian product of the sweep in multirun.yaml), and writes into ``--out`` (default: the
multirun folder):

    missing_jobs.txt   the failed (folder without results.json) and absent jobs, by overrides
    results.csv        one row per finished job
    summary.txt        model x episodes -> success rate [95% CI]
    success_rate.png   success rate against training episodes per model, 95% CI bands
    samples.png        GAN and GANDI samples for one omega over its on-target actions
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from hydra.core.override_parser.overrides_parser import OverridesParser
from matplotlib.ticker import MaxNLocator
from omegaconf import OmegaConf

from gandi.callbacks import epoch_checkpoint_name
from gandi.errors import CheckpointError
from gandi.experience import Episode
from gandi.io import atomic_write, atomic_write_text
from gandi.plots import plt
from gandi.samplers import GeneratorSampler

# The paper's order of the samplers; models not listed here follow, alphabetically.
MODEL_ORDER = ("uniform", "gan", "gan_unweighted", "gandi")
MODEL_COLOURS = {"uniform": "0.4", "gan": "tab:blue", "gan_unweighted": "tab:orange", "gandi": "tab:red"}
EPISODE_FREE_MODELS = frozenset({"uniform"})  # their success rate does not depend on train.episodes
SAMPLE_MODELS = ("gan", "gandi")
REQUIRED_KEYS = ("domain", "model", "episodes", "seed", "success_rate", "ci95_low", "ci95_high", "repetitions")
CSV_COLUMNS = (*REQUIRED_KEYS, "chosen_epoch", "job")
N_SAMPLES = 1000


class ReportError(ValueError):
    """The multirun folder or one of its files is not what the report needs; the message names it."""


@dataclass(frozen=True)
class FinishedJob:
    folder: Path
    overrides: dict[str, str]
    results: dict[str, Any]


@dataclass(frozen=True)
class MissingJob:
    overrides: dict[str, str]
    folder: Path | None  # None: the sweep should have made this job but there is no folder

    def describe(self, keys: Sequence[str]) -> str:
        """The job by its overrides (only ``keys``, the swept ones, when given) and what is wrong."""
        shown = [f"{k}={v}" for k, v in self.overrides.items() if not keys or k in keys]
        why = "no job folder" if self.folder is None else f"{self.folder.name}: no results.json (failed or unfinished)"
        return f"{' '.join(shown) or '(no overrides)'}  [{why}]"


@dataclass(frozen=True)
class Sweep:
    folder: Path
    finished: list[FinishedJob]
    missing: list[MissingJob]
    swept_keys: tuple[str, ...]  # keys with more than one value in the sweep; empty without multirun.yaml
    has_multirun_yaml: bool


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


# ---------------------------------------------------------------- gathering the jobs

def parse_overrides(strings: Sequence[str], source: Path) -> dict[str, str]:
    """Hydra override strings as {key: value}, in Hydra's own rendering (``false`` -> ``False``)."""
    try:
        parsed = OverridesParser.create().parse_overrides(list(strings))
    except Exception as e:  # Hydra raises OverrideParseException and others
        raise ReportError(f"{source}: overrides do not parse: {e}") from e
    return {o.get_key_element(): o.get_value_element_as_str() for o in parsed}


def expected_jobs(multirun_yaml: Path) -> list[dict[str, str]]:
    """The jobs the basic sweeper makes from multirun.yaml: the cartesian product of the
    comma-separated values in hydra.sweeper.params and hydra.overrides.task (later keys win)."""
    try:
        hydra_cfg = OmegaConf.load(multirun_yaml).hydra
        task = list(hydra_cfg.overrides.task)
        params = OmegaConf.select(hydra_cfg, "sweeper.params") or {}
    except Exception as e:  # a YAML or OmegaConf error: either way the file is not usable
        raise ReportError(f"{multirun_yaml}: not a Hydra multirun record (hydra.overrides.task): {e}") from e
    strings = [f"{k}={v}" for k, v in params.items()] + task
    try:
        parsed = OverridesParser.create().parse_overrides(strings)
    except Exception as e:
        raise ReportError(f"{multirun_yaml}: sweep overrides do not parse: {e}") from e
    choices: dict[str, list[str]] = {}
    for o in parsed:
        if o.is_sweep_override() and not o.is_discrete_sweep():
            raise ReportError(f"{multirun_yaml}: {o.input_line!r} is not a list of values; only the basic sweeper's "
                              "cartesian products are supported")
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        choices[o.get_key_element()] = values
    jobs = [dict(zip(choices, combo)) for combo in itertools.product(*choices.values())]
    # re-render each job the way Hydra writes a job's overrides.yaml, so the two compare equal
    return [parse_overrides([f"{k}={v}" for k, v in job.items()], multirun_yaml) for job in jobs]


def read_results(path: Path) -> dict[str, Any]:
    """A planning job's results.json, checked for the keys the report reads."""
    try:
        results = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ReportError(f"{path}: not valid JSON: {e}") from e
    absent = [k for k in REQUIRED_KEYS if k not in results]
    if absent:
        raise ReportError(f"{path}: no {', '.join(absent)}; the report covers planning-domain results")
    if results["model"] not in EPISODE_FREE_MODELS and results["episodes"] is None:
        raise ReportError(f"{path}: episodes is null for the learned model {results['model']!r}")
    return results


def read_job_overrides(folder: Path) -> dict[str, str]:
    path = folder / ".hydra" / "overrides.yaml"
    try:
        strings = OmegaConf.load(path)
    except Exception as e:
        raise ReportError(f"{path}: not readable: {e}") from e
    if not OmegaConf.is_list(strings):
        raise ReportError(f"{path}: expected a YAML list of key=value overrides")
    return parse_overrides([str(s) for s in strings], path)


def job_folders(sweep_dir: Path) -> list[Path]:
    """Subfolders holding a Hydra job record (``.hydra/overrides.yaml``), by job number then name."""
    def job_number(folder: Path) -> int:
        prefix = folder.name.split("_", 1)[0]
        return int(prefix) if prefix.isdigit() else sys.maxsize

    folders = [p for p in sweep_dir.iterdir() if (p / ".hydra" / "overrides.yaml").is_file()]
    return sorted(folders, key=lambda p: (job_number(p), p.name))


def gather(sweep_dir: str | Path) -> Sweep:
    """Every job of the multirun in ``sweep_dir``: finished ones and failed or absent ones."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise ReportError(f"{sweep_dir}: no such folder")
    multirun_yaml = sweep_dir / "multirun.yaml"
    folders = job_folders(sweep_dir)
    if not multirun_yaml.is_file() and not folders:
        raise ReportError(f"{sweep_dir}: not a multirun folder (no multirun.yaml and no job folders with "
                          ".hydra/overrides.yaml)")
    finished, missing, seen = [], [], []
    for folder in folders:
        overrides = read_job_overrides(folder)
        seen.append(overrides)
        if (folder / "results.json").is_file():
            finished.append(FinishedJob(folder, overrides, read_results(folder / "results.json")))
        else:
            missing.append(MissingJob(overrides, folder))
    expected = expected_jobs(multirun_yaml) if multirun_yaml.is_file() else []
    missing += [MissingJob(job, None) for job in expected if job not in seen]
    swept = tuple(k for k in (expected[0] if expected else {}) if len({job[k] for job in expected}) > 1)
    return Sweep(sweep_dir, finished, missing, swept, multirun_yaml.is_file())


def missing_report(sweep: Sweep) -> str:
    """The text of missing_jobs.txt."""
    lines = [f"# {sweep.folder}: {len(sweep.missing)} failed or missing job(s), {len(sweep.finished)} finished"]
    if not sweep.has_multirun_yaml:
        lines.append("# no multirun.yaml: jobs whose folder is absent altogether cannot be named")
    lines += [job.describe(sweep.swept_keys) for job in sweep.missing]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- table and curves

def model_rank(model: str) -> tuple[int, str]:
    return (MODEL_ORDER.index(model), "") if model in MODEL_ORDER else (len(MODEL_ORDER), model)


def episodes_rank(episodes: int | None) -> int:
    return -1 if episodes is None else int(episodes)


def csv_rows(jobs: Sequence[FinishedJob]) -> list[dict[str, Any]]:
    """One row per finished job, sorted by model (the paper's order), episodes, seed."""
    rows = [{**{k: job.results[k] for k in REQUIRED_KEYS}, "chosen_epoch": job.results.get("chosen_epoch"),
             "job": job.folder.name} for job in jobs]
    return sorted(rows, key=lambda r: (model_rank(r["model"]), episodes_rank(r["episodes"]), r["seed"], r["job"]))


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if r[k] is None else r[k] for k in CSV_COLUMNS} for r in rows)
    return buf.getvalue()


def aggregate(rows: Sequence[dict[str, Any]]) -> list[Point]:
    """Per (model, episodes): mean success rate over seeds, band from the lowest ci95_low to the
    highest ci95_high; episode-free models pool all their jobs into one point."""
    groups: dict[tuple[str, int | None], list[dict[str, Any]]] = {}
    for r in rows:
        episodes = None if r["model"] in EPISODE_FREE_MODELS else int(r["episodes"])
        groups.setdefault((r["model"], episodes), []).append(r)
    points = [Point(model, episodes, float(np.mean([r["success_rate"] for r in g])), min(r["ci95_low"] for r in g),
                    max(r["ci95_high"] for r in g), len({r["seed"] for r in g})) for (model, episodes), g in groups.items()]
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
            curves.append(Curve(model, np.array([p.episodes for p in g], float), np.array([p.mean for p in g]),
                                np.array([p.low for p in g]), np.array([p.high for p in g]), max(p.n_seeds for p in g)))
    return curves


def success_figure(curves: Sequence[Curve], domain: str):
    """Success rate against training episodes, one colour per model, 95% CI shaded."""
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    fallback = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"][4:])
    for c in curves:
        colour = MODEL_COLOURS.get(c.model) or next(fallback, "black")
        label = c.model if c.max_seeds == 1 else f"{c.model} (mean of {c.max_seeds} seeds)"
        flat = c.model in EPISODE_FREE_MODELS
        ax.plot(c.x, c.mean, color=colour, label=label, linestyle="--" if flat else "-", marker=None if flat else "o",
                markersize=4)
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


# ---------------------------------------------------------------- samples figure

def pick_sample_job(jobs: Sequence[FinishedJob], model: str, episodes: int | None) -> FinishedJob | None:
    """The finished ``model`` job with the most episodes (or exactly ``episodes``); lowest seed on a tie."""
    candidates = [j for j in jobs if j.results["model"] == model
                  and (episodes is None or int(j.results["episodes"]) == episodes)]
    if not candidates:
        return None
    return max(candidates, key=lambda j: (int(j.results["episodes"]), -int(j.results["seed"]), j.folder.name))


def chosen_checkpoint(job: FinishedJob) -> Path:
    epoch = job.results.get("chosen_epoch")
    if epoch is None:
        raise ReportError(f"{job.folder / 'results.json'}: no chosen_epoch, so no checkpoint to sample from")
    return job.folder / "checkpoints" / epoch_checkpoint_name(int(epoch))


def cache_episodes(job: FinishedJob) -> list[Episode]:
    """Every episode listed in the manifest of the job's experience cache."""
    cache = (job.results.get("experience") or {}).get("cache")
    if cache is None:
        raise ReportError(f"{job.folder / 'results.json'}: no experience.cache, so no on-target data")
    manifest_path = Path(cache) / "manifest.json"
    try:
        entries = json.loads(manifest_path.read_text())["episodes"]
    except FileNotFoundError as e:
        raise ReportError(f"{manifest_path}: no such file (experience cache of {job.folder.name})") from e
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as e:
        raise ReportError(f"{manifest_path}: not an experience manifest: {e}") from e
    return [Episode.from_file(Path(cache) / entry["file"]) for entry in entries]


def first_omega(episodes: Sequence[Episode], n_obj: int, source: Path) -> np.ndarray:
    """The omega of the first episode with ``n_obj`` objects (omega = [n_obj, size]), else of
    the first episode (a small sweep may have none with n_obj; the figure's title says which)."""
    if not episodes:
        raise ReportError(f"{source}: this experience cache holds no episodes")
    for e in episodes:
        if int(round(float(e.omega[0]))) == n_obj:
            return e.omega
    return episodes[0].omega


def on_target_actions(episodes: Sequence[Episode], omega: np.ndarray) -> np.ndarray:
    matching = [e.on_actions for e in episodes if np.array_equal(e.omega, omega)]
    return np.concatenate(matching) if matching else np.zeros((0, 2))


def samples_figure(jobs: dict[str, FinishedJob], n_obj: int):
    """One panel per job: its generator's samples (blue) for one omega over that omega's
    on-target actions (green), axes limited to the checkpoint's action box."""
    episodes = {model: cache_episodes(job) for model, job in jobs.items()}
    first = next(iter(jobs))
    omega = first_omega(episodes[first], n_obj, Path(jobs[first].results["experience"]["cache"]))
    fig, axes = plt.subplots(1, len(jobs), figsize=(4.2 * len(jobs), 3.6), dpi=120, squeeze=False)
    for ax, (model, job) in zip(axes[0], jobs.items()):
        sampler = GeneratorSampler.from_checkpoint(chosen_checkpoint(job))
        generated = sampler.sample(omega, N_SAMPLES, np.random.default_rng(0))
        targets = on_target_actions(episodes[model], omega)
        ax.scatter(generated[:, 0], generated[:, 1], s=4, alpha=0.4, c="tab:blue", label=f"{model} samples")
        ax.scatter(targets[:, 0], targets[:, 1], s=12, alpha=0.9, c="tab:green", label="on-target")
        low, high = sampler.scaler.low, sampler.scaler.high
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        ax.set_xlabel("action 0")
        ax.set_ylabel("action 1")
        ax.set_title(f"{model}, {job.results['episodes']} episodes (epoch {job.results['chosen_epoch']})", fontsize=9)
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"omega = [n_obj {omega[0]:.0f}, size {omega[1]:.3f}]: {N_SAMPLES} samples each", fontsize=9)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------- writing

def save_figure(fig, path: Path) -> Path:
    try:
        return atomic_write(path, lambda f: fig.savefig(f, format="png"))
    finally:
        plt.close(fig)


def sample_jobs(jobs: Sequence[FinishedJob], episodes: int | None, say: Callable[[str], None]) -> dict[str, FinishedJob]:
    """The gan and gandi jobs to sample from, by model; a note for each one that is not usable."""
    picked = {}
    for model in SAMPLE_MODELS:
        job = pick_sample_job(jobs, model, episodes)
        if job is None:
            say(f"samples.png: no finished model={model} job" + ("" if episodes is None else f" with episodes={episodes}"))
        elif job.results.get("chosen_epoch") is None:
            say(f"samples.png: {job.folder / 'results.json'} has no chosen_epoch; model={model} left out")
        else:
            picked[model] = job
    return picked


def write_report(sweep_dir: str | Path, out: str | Path | None = None, episodes: int | None = None,
                 n_obj: int = 5, say: Callable[[str], None] = print) -> list[Path]:
    """Write the report files into ``out`` (default: the multirun folder) and return their paths;
    the missing jobs, the summary table and notes on skipped parts go to ``say`` as they come."""
    sweep = gather(sweep_dir)
    out = Path(out) if out is not None else sweep.folder
    missing = missing_report(sweep)
    say(missing)
    written = [atomic_write_text(out / "missing_jobs.txt", missing)]
    rows = csv_rows(sweep.finished)
    written.append(atomic_write_text(out / "results.csv", csv_text(rows)))
    if not rows:
        say("no finished jobs: no summary table or figures")
        return written
    points = aggregate(rows)
    table = summary_table(points)
    say(table)
    written.append(atomic_write_text(out / "summary.txt", table))
    domains = "/".join(sorted({r["domain"] for r in rows}))
    written.append(save_figure(success_figure(success_curves(points), domains), out / "success_rate.png"))
    jobs = sample_jobs(sweep.finished, episodes, say)
    if jobs:
        written.append(save_figure(samples_figure(jobs, n_obj), out / "samples.png"))
    else:
        say("samples.png skipped: no gan or gandi job to sample from")
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gandi.report", description=__doc__.split("\n\n")[0])
    parser.add_argument("multirun", type=Path, help="the sweep folder (holds multirun.yaml and the job folders)")
    parser.add_argument("--out", type=Path, default=None, help="where to write the report (default: the sweep folder)")
    parser.add_argument("--episodes", type=int, default=None,
                        help="samples.png: the gan/gandi jobs with this many episodes (default: the most)")
    parser.add_argument("--n-obj", type=int, default=5,
                        help="samples.png: omega of the first on-target episode with this many objects (default 5)")
    args = parser.parse_args(argv)
    try:
        written = write_report(args.multirun, args.out, args.episodes, args.n_obj)
    except (ReportError, CheckpointError) as e:  # ExperienceError is a CheckpointError
        print(f"error: {e}", file=sys.stderr)
        return 1
    print("wrote:\n" + "\n".join(f"  {p}" for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())

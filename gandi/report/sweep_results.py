"""The jobs of a Hydra multirun: finished ones with their results.json, and the failed or absent
ones (against the cartesian product of the sweep in multirun.yaml)."""

from __future__ import annotations

import csv
import io
import itertools
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from gandi.learn.models import MODELS

REQUIRED_KEYS = ("domain", "model", "episodes", "seed", "success_rate", "ci95_low", "ci95_high", "repetitions")
TOY_KEYS = ("domain", "model", "seed", "n_p", "n_q", "distance_to_p", "off_mode_fraction")
# untrained models: their success rate does not depend on train.episodes
EPISODE_FREE_MODELS = frozenset(name for name, spec in MODELS.items() if not spec.trained)


class ReportError(ValueError):
    """The multirun folder or one of its files is not what the report needs; the message names it."""


def run_name(folder: Path) -> str:
    """A run folder by its job folder's name, and its seed folder in a ``train.seeds`` job
    (``3_gan_ep10_seed0/seed1``)."""
    return folder.name if (folder / ".hydra").is_dir() else f"{folder.parent.name}/{folder.name}"


@dataclass(frozen=True)
class FinishedJob:
    folder: Path  # the run folder: the job's, or one seed folder of a train.seeds job
    overrides: dict[str, str]
    results: dict[str, Any]


@dataclass(frozen=True)
class MissingJob:
    overrides: dict[str, str]
    folder: Path | None  # None: the sweep should have made this job but there is no folder

    def describe(self, keys: Sequence[str]) -> str:
        """The job by its overrides (only ``keys``, the swept ones, when given) and what is wrong."""
        shown = [f"{k}={v}" for k, v in self.overrides.items() if not keys or k in keys]
        why = (
            "no job folder"
            if self.folder is None
            else f"{run_name(self.folder)}: no results.json (failed or unfinished)"
        )
        return f"{' '.join(shown) or '(no overrides)'}  [{why}]"


@dataclass(frozen=True)
class Sweep:
    folder: Path
    finished: list[FinishedJob]
    missing: list[MissingJob]
    swept_keys: tuple[str, ...]  # keys with more than one value in the sweep; empty without multirun.yaml
    has_multirun_yaml: bool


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
            raise ReportError(
                f"{multirun_yaml}: {o.input_line!r} is not a list of values; only the basic sweeper's "
                "cartesian products are supported"
            )
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        choices[o.get_key_element()] = values
    jobs = [dict(zip(choices, combo)) for combo in itertools.product(*choices.values())]
    # re-render each job the way Hydra writes a job's overrides.yaml, so the two compare equal
    return [parse_overrides([f"{k}={v}" for k, v in job.items()], multirun_yaml) for job in jobs]


def read_results(path: Path) -> dict[str, Any]:
    """A job's results.json (a planning run's or the toy's), checked for the keys the report reads."""
    try:
        results = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ReportError(f"{path}: not valid JSON: {e}") from e
    toy = "distance_to_p" in results  # gandi.report.toy_report
    absent = [k for k in (TOY_KEYS if toy else REQUIRED_KEYS) if k not in results]
    if absent:
        kind = "a toy run" if toy else "a planning run"
        raise ReportError(f"{path}: no {', '.join(absent)}, which the report reads from {kind}'s results")
    if not toy and results["model"] not in EPISODE_FREE_MODELS and results["episodes"] is None:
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


def run_folders(job: Path) -> list[Path]:
    """The run folders of a job folder: itself, or with ``train.seeds`` its ``seed<N>/`` folders."""
    seeds = sorted((p for p in job.glob("seed*") if p.is_dir() and p.name[4:].isdigit()), key=lambda p: int(p.name[4:]))
    return seeds or [job]


def gather(sweep_dir: str | Path) -> Sweep:
    """Every job of the multirun in ``sweep_dir``: finished ones and failed or absent ones."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise ReportError(f"{sweep_dir}: no such folder")
    multirun_yaml = sweep_dir / "multirun.yaml"
    folders = job_folders(sweep_dir)
    if not multirun_yaml.is_file() and not folders:
        raise ReportError(
            f"{sweep_dir}: not a multirun folder (no multirun.yaml and no job folders with .hydra/overrides.yaml)"
        )
    finished, missing, seen = [], [], []
    for folder in folders:
        overrides = read_job_overrides(folder)
        seen.append(overrides)
        for run in run_folders(folder):  # a train.seeds job holds one run folder per seed
            if (run / "results.json").is_file():
                finished.append(FinishedJob(run, overrides, read_results(run / "results.json")))
            else:
                missing.append(MissingJob(overrides, run))
    expected = expected_jobs(multirun_yaml) if multirun_yaml.is_file() else []
    missing += [MissingJob(job, None) for job in expected if job not in seen]
    swept = tuple(k for k in (expected[0] if expected else {}) if len({job[k] for job in expected}) > 1)
    return Sweep(sweep_dir, finished, missing, swept, multirun_yaml.is_file())


def gather_folders(folders: Sequence[str | Path]) -> Sweep:
    """Every run of several folders as one: each a sweep (``gather``), a run folder (its
    results.json), or a ``train.seeds`` job folder (its ``seed<N>/`` runs)."""
    sweeps = []
    for folder in map(Path, folders):
        runs = [r for r in run_folders(folder) if (r / "results.json").is_file()]
        if folder.is_dir() and runs and not (folder / "multirun.yaml").is_file():
            # a run folder's own overrides tell its sampler's variants apart, as a sweep's do
            given = read_job_overrides(folder) if (folder / ".hydra" / "overrides.yaml").is_file() else {}
            finished = [FinishedJob(r, given, read_results(r / "results.json")) for r in runs]
            sweeps.append(Sweep(folder, finished, [], (), False))
        else:
            sweeps.append(gather(folder))
    if len(sweeps) == 1:
        return sweeps[0]
    swept = tuple(dict.fromkeys(k for s in sweeps for k in s.swept_keys))
    return Sweep(
        sweeps[0].folder,
        [job for s in sweeps for job in s.finished],
        [job for s in sweeps for job in s.missing],
        swept,
        all(s.has_multirun_yaml for s in sweeps),
    )


def missing_report(sweep: Sweep) -> str:
    """The text of missing_jobs.txt."""
    lines = [f"# {sweep.folder}: {len(sweep.missing)} failed or missing job(s), {len(sweep.finished)} finished"]
    if not sweep.has_multirun_yaml:
        lines.append("# no multirun.yaml: jobs whose folder is absent altogether cannot be named")
    lines += [job.describe(sweep.swept_keys) for job in sweep.missing]
    return "\n".join(lines) + "\n"


def csv_text(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """``rows`` as CSV with these columns, None as an empty cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if r[k] is None else r[k] for k in columns} for r in rows)
    return buf.getvalue()

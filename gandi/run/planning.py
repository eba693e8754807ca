"""The planning experiment, in the stages of ``gandi.run.job`` (named as there, in its log
lines and in ``results.json``'s ``stage_seconds``):

1. collect: successful uniform-sampler searches on training instances (cached, see experience);
2. targets (``gandi.learn.fitting``): what the sampler fits from them (GANDI's ratio and pool);
3. train: the configured sampler on the first ``train.episodes`` episodes, a checkpoint an epoch;
4. selection (the paper's protocol): every ``eval.select_every``-th epoch's weights plan
   ``eval.select_trials`` selection instances; the epoch with the most successes is chosen;
5. evaluation: the chosen weights plan ``eval.repetitions`` held-out instances; success rate
   with a 95% Wilson interval. ``model=uniform`` skips 1-4; then ``gandi.run.job`` writes the
   run folder.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from gandi.config.groups import EvalSettings
from gandi.config.identity import experience_fields, instance_fields
from gandi.config.seed_ranges import check_seed_ranges
from gandi.config.settings import RunSettings
from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.progress import Progress
from gandi.core.rng import collection_planner
from gandi.evaluate.trials import (
    UNIFORM,
    TrialRunner,
    TrialSetup,
    checkpoint_epochs,
    coverage,
    select_epoch,
    selection_epochs,
    summarize,
)
from gandi.learn.options import family_of
from gandi.learn.registry import model_spec
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training.module_fit import HELD_OUT_NLL
from gandi.learn.training_job import BaseTries, TrainedSampler, TrainingRequest
from gandi.plan.data import ActionScaler
from gandi.plan.experience import (
    Episode,
    ExperienceCache,
    collect,
    labelled_actions,
    labelled_base_tries,
    labelled_draws,
    n_draws,
)
from gandi.plan.instances import InstanceStore, instance_cache_dir
from gandi.plan.outcomes import TRIALS_FILE, trial_rows
from gandi.plan.samplers import TryRecorder, domain_uniform_sampler, learns_base_proposal
from gandi.plan.search import Budget, PlannerSettings
from gandi_tasks.base import PlanningDomain

log = logging.getLogger(__name__)


def evaluation_settings(run: RunSettings) -> PlannerSettings:
    """The planner for selection and evaluation: with ``eval.time_limit`` its budget is that many
    seconds only (the paper's protocol, on the planner's clock), else the planner's own; with
    ``model.prefilter``, redrawing the domain's cheap refusals (experience is collected without)."""
    planner = run.planned.with_prefilter(run.prefilter_draws)
    if run.eval.time_limit is None:
        return planner
    return planner.with_budget(Budget(seconds=float(run.eval.time_limit), clock=planner.budget.clock))


def experience_cache(run: RunSettings, domain: PlanningDomain) -> ExperienceCache:
    """The cache of uniform-sampler episodes, keyed by the domain, the planner as configured
    and the first instance seed of the run's training seed (``CollectSettings.first_seed``)."""
    fields = experience_fields(run.domain, run.planner_config, run.collect.first_seed(run.seed))
    if run.planned.budget.seconds is not None:
        log.warning("collecting under a seconds budget: the data depend on this machine's speed")
    return ExperienceCache(Path(run.collect.cache_dir) / domain.name, fields)


def instance_dir(run: RunSettings) -> Path | None:
    """Where instances are cached (``collect.cache_instances``), keyed by the domain config."""
    if not run.collect.cache_instances:
        return None
    return instance_cache_dir(run.collect.cache_dir, run.domain_name, instance_fields(run.domain))


def collect_experience(
    run: RunSettings, domain: PlanningDomain, n_episodes: int
) -> tuple[list[Episode], ExperienceCache]:
    """The first ``n_episodes`` successful uniform-sampler episodes (collected or from the cache),
    planned under the planner's own budget."""
    cache = experience_cache(run, domain)
    uniform = domain_uniform_sampler(domain)
    instances = InstanceStore(domain, instance_dir(run))
    planner = run.planned

    recorder = uniform if isinstance(uniform, TryRecorder) else None  # stow's base search
    if recorder is not None:
        recorder.recording = True

    def run_episode(seed: int) -> Episode | None:
        instance = instances.get(seed)
        result = planner.plan(domain, instance, uniform, collection_planner(seed), record_draws=True)
        tries = None if recorder is None else recorder.take_tries()
        if not result.success:
            return None
        return Episode.from_search(seed, domain.omega(instance), domain.initial_state(instance), result, tries)

    first = run.collect.first_seed(run.seed)
    check_seed_ranges(first, run.eval, first + 1)  # before any search: the range must not start among them
    with cache.locked():  # parallel sweep jobs share the cache
        log.info("experience cache %s: %d episodes there, %d wanted", cache.dir, cache.n_success, n_episodes)
        episodes = collect(
            cache,
            n_episodes,
            run_episode,
            max_searches=run.collect.max_searches,
            progress_every_seconds=run.collect.progress_every_seconds,
            seed_end=run.collect.seed_end(run.seed),
        )
        check_seed_ranges(first, run.eval, int(cache.manifest["next_seed"]))
    return episodes, cache


def base_tries(domain: PlanningDomain, episodes: list[Episode], cache: ExperienceCache) -> BaseTries | None:
    """Stow's bases tried, for a learned base proposal (``domain.base_proposal=learned``); None
    where the domain does not ask for one. A cache collected before the tries were kept is refused."""
    if not learns_base_proposal(domain):
        return None
    draws = labelled_base_tries(episodes)
    if draws is None:
        raise ConfigError(
            f"domain.base_proposal: learned learns from the bases the searches tried, and the experience cache "
            f"{cache.dir} was collected before the episodes kept them (episode format 2 or older); recollect it: "
            "move that folder away, or set collect.cache_dir to a new one"
        )
    low, high = np.asarray(domain.action_low, float), np.asarray(domain.action_high, float)
    return BaseTries(draws, ActionScaler(low, high))


def needs_draws(run: RunSettings) -> bool:
    """Whether the run's model learns from every draw of the searches (``ModelOptions.needs_draws``)."""
    return run.learn.options is not None and run.learn.options.needs_draws


def select_checkpoint(
    run: RunSettings, runner: TrialRunner, ckpt_dir: Path, logger: TensorBoardLogger | None
) -> tuple[int, dict[int, float]]:
    """The paper's selection: test the weights of every ``eval.select_every``-th epoch."""
    available = checkpoint_epochs(ckpt_dir)
    epochs = selection_epochs(list(available), run.eval.select_every)
    if not epochs:
        raise ConfigError(f"{ckpt_dir}: no epoch_XXX.pt checkpoints to select from")
    seeds = run.eval.selection_seeds()
    successes: dict[int, int] = {}
    progress = Progress("selection", len(epochs) * len(seeds), "trials", log, run.eval.progress_every_seconds)
    for epoch in epochs:
        trials = runner.run(str(available[epoch]), seeds, progress=progress)
        successes[epoch] = sum(t.success for t in trials)
        if logger is not None:
            anatomy = coverage(trials)
            logger.log_metrics(
                {
                    "eval/success_rate": successes[epoch] / len(seeds),
                    **{f"eval/{k}": v for k, v in anatomy.items() if isinstance(v, float)},
                },
                step=epoch,
            )
        progress.update(0, f"epoch {epoch}: {successes[epoch]}/{len(seeds)} solved")
    progress.close()
    chosen = select_epoch(successes)
    log.info(
        "selection: %d epochs x %d trials; best epoch %d (%d/%d solved)",
        len(epochs),
        len(seeds),
        chosen,
        successes[chosen],
        len(seeds),
    )
    return chosen, {e: s / len(seeds) for e, s in successes.items()}


def select_by_likelihood(ckpt_dir: Path) -> tuple[int, dict[int, float]]:
    """The epoch whose checkpoint holds the lowest held-out negative log-likelihood, and each
    epoch's; ties go to the earliest, and an epoch whose likelihood is not finite (a diverged
    fit's, whose weights are too) is never chosen. No searches."""
    nll = {}
    for epoch, path in sorted(checkpoint_epochs(ckpt_dir).items()):
        metrics = load_checkpoint(path, GENERATOR_FORMAT).get("metrics") or {}
        if HELD_OUT_NLL not in metrics:
            raise CheckpointError(
                f"{path}: holds no {HELD_OUT_NLL}, so eval.select_by=nll cannot choose among its epochs"
            )
        nll[epoch] = float(metrics[HELD_OUT_NLL])
    if not nll:
        raise ConfigError(f"{ckpt_dir}: no epoch_XXX.pt checkpoints to select from")
    finite = [e for e in nll if math.isfinite(nll[e])]
    if not finite:
        raise CheckpointError(
            f"{ckpt_dir}: no epoch has a finite {HELD_OUT_NLL} ({nll}): the fit diverged before its first "
            "checkpoint (train.checkpoint_every), so no epoch can plan"
        )
    chosen = min(finite, key=lambda e: (nll[e], e))
    log.info("selection by held-out NLL: %d epochs; best epoch %d (%.4f)", len(nll), chosen, nll[chosen])
    return chosen, nll


def print_side_by_side(model: str, learned: dict[str, Any], uniform: dict[str, Any]) -> None:
    rows = [(model, learned), ("uniform", uniform)]
    lines = [f"{'sampler':16s} {'success':>8s}  95% CI (Wilson)"]
    lines += [f"{name:16s} {r['success_rate']:8.2f}  [{r['ci95_low']:.2f}, {r['ci95_high']:.2f}]" for name, r in rows]
    print("\n".join(lines), flush=True)


class PlanningExperiment:
    """The planning experiment's stages (the module's docstring) for ``gandi.run.job``."""

    eval_keys = frozenset(f.name for f in fields(EvalSettings)) - EvalSettings.TOY_KEYS
    learns_untrained = False
    selects = True

    def __init__(self, run: RunSettings, domain: PlanningDomain, workdir: Path, logger: TensorBoardLogger):
        self.run, self.domain, self.workdir, self.logger = run, domain, workdir, logger
        self.evaluation_planner = evaluation_settings(run)
        self.model = model_spec(run.model, run.learn.options)
        if run.eval.select_by == "nll" and not self.model.held_out_likelihood:
            raise ConfigError(
                f"eval.select_by: nll chooses by a held-out likelihood, and model={run.model} with its family "
                "logs none (model.family=flow does); use eval.select_by=trials"
            )
        self.out: dict[str, Any] = {
            "episodes": run.episodes,
            "budget": asdict(self.evaluation_planner.budget),
            "uniform_mix": run.eval.uniform_mix,
            "context": run.domain.get("context"),
            "family": family_of(run.learn.options),
        }
        self.spec = UNIFORM  # the weights evaluated: UNIFORM or a checkpoint's path
        self.outcomes: list[dict[str, Any]] = []  # the evaluation's trials.csv rows (gandi.plan.outcomes)
        self._runner: TrialRunner | None = None

    def collect(self) -> TrainingRequest:
        run, domain = self.run, self.domain
        if run.episodes is None:
            raise ConfigError(f"train.episodes: must be set for model={run.model} on {domain.name} (got null)")
        if learns_base_proposal(domain) and not self.model.stages_bases:
            raise ConfigError(
                f"domain.base_proposal: learned orders sir's staged base search, and model={run.model} runs none; "
                "set domain.base_proposal=uniform"
            )
        episodes, cache = collect_experience(run, domain, run.episodes)
        self.out["experience"] = {
            "cache": str(cache.dir.resolve()),
            "episodes": len(episodes),
            "n_draws": n_draws(episodes),  # every action the searches drew, the infeasible ones included
            "failed_searches": len(cache.manifest["failed_seeds"]),
            "seed_start": int(cache.fields["seed_start"]),  # the dataset: its first instance seed
            "shared_across_seeds": run.collect.shared_across_seeds,
            "episode_seeds": [e.seed for e in episodes],
        }
        view = self.model.view(domain, run.learn.options)  # what the model learns of an action
        data = labelled_actions(episodes, view.rows)
        draws = labelled_draws(episodes, view.rows) if needs_draws(run) else None
        if needs_draws(run) and draws is None:
            raise ConfigError(
                f"model.feasibility: learns from every draw of the searches, and the experience cache {cache.dir} "
                "was collected before the episodes kept them (episode format 1); recollect it: move that folder "
                "away, or set collect.cache_dir to a new one"
            )
        return TrainingRequest(
            run.learn, data, view.scaler, self.workdir, self.logger, draws, base_tries(domain, episodes, cache)
        )

    @property
    def runner(self) -> TrialRunner:
        """The trial runner of selection and evaluation (its workers started once)."""
        if self._runner is None:
            self._runner = TrialRunner(
                TrialSetup.for_run(self.run, self.evaluation_planner, instance_dir(self.run)),
                workers=self.run.eval.workers,
                progress_every_seconds=self.run.eval.progress_every_seconds,
            )
        return self._runner

    def selection(self, trained: TrainedSampler | None) -> None:
        ckpt_dir = self.workdir / "checkpoints"
        if self.model.selects_epoch and self.run.eval.select_by == "nll":
            self.out["chosen_epoch"], self.out["selection_nll"] = select_by_likelihood(ckpt_dir)
            self.spec = str(checkpoint_epochs(ckpt_dir)[self.out["chosen_epoch"]])
        elif self.model.selects_epoch:
            self.out["chosen_epoch"], self.out["selection"] = select_checkpoint(
                self.run, self.runner, ckpt_dir, self.logger
            )
            self.spec = str(checkpoint_epochs(ckpt_dir)[self.out["chosen_epoch"]])
        else:  # no epochs to choose among (sir): its one checkpoint plans
            self.spec = str(ckpt_dir / str(self.model.checkpoint))

    def evaluation(self, trained: TrainedSampler | None) -> None:
        run, out, budget = self.run, self.out, self.evaluation_planner.budget
        seeds, repeats = run.eval.eval_seeds(), run.eval.searches_per_instance
        paired = run.eval.compare_uniform and self.model.trained
        if paired:  # each pair back to back, alternating which goes first
            trials, uniform_trials = self.runner.run_pairs(
                self.spec, seeds, label=f"evaluate {run.model} and uniform, interleaved", repeats=repeats
            )
        else:
            trials = self.runner.run(self.spec, seeds, label=f"evaluate {run.model}", repeats=repeats)
        out.update(summarize(trials, budget), planner_seeds=repeats, trials_file=TRIALS_FILE, interleaved=paired)
        self.outcomes = trial_rows(trials, run.model, run.seed)
        if paired:
            self.outcomes += trial_rows(uniform_trials, UNIFORM, run.seed)
            uniform = summarize(uniform_trials, budget)
            out["uniform"] = {
                k: uniform[k]
                for k in (
                    "success_rate",
                    "ci95_low",
                    "ci95_high",
                    "repetitions",
                    "mean_checks",
                    "mean_planning_seconds",
                    "mean_cpu_seconds",
                    "success_by_budget",
                )
            }
            print_side_by_side(run.model, out, uniform)
        self.logger.log_metrics({"eval/final_success_rate": out["success_rate"]}, step=int(out.get("chosen_epoch", 0)))
        log_anytime_curves(self.logger, "eval", out["success_by_budget"])
        if "uniform" in out:
            log_anytime_curves(self.logger, "eval_uniform", out["uniform"]["success_by_budget"])

    def close(self) -> None:
        if self._runner is not None:
            self._runner.close()


def log_anytime_curves(logger: TensorBoardLogger, prefix: str, curves: dict[str, list[list[float]]]) -> None:
    """Each unit's curve as a scalar series whose step is the budget (seconds in milliseconds,
    since TensorBoard steps are integers): ``<prefix>/success_by_samples``, ``_by_checks``,
    ``_by_cpu_milliseconds`` and ``_by_wall_milliseconds``."""
    timed = {"seconds": "cpu_milliseconds", "wall_seconds": "wall_milliseconds"}
    for unit, rows in curves.items():
        tag, scale = f"{prefix}/success_by_{timed.get(unit, unit)}", 1000.0 if unit in timed else 1.0
        for budget, rate in rows:
            logger.log_metrics({tag: rate}, step=int(round(budget * scale)))

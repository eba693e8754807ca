"""``python -m gandi.diagnose``: measure a planning domain's search regime on held-out instances.

Same config groups as ``gandi.main``; writes ``diagnostics.json`` into the run folder and a
table to the log. What it measures (keys of diagnostics.json):

- ``dead_end_fraction_by_depth[d]``: at states reached by random uniform rollouts (each step
  takes a random feasible, solvable child, so every rollout state is live), the share of
  feasible uniform actions whose next state is a dead end (``gandi.plan.solvability``). Depth d is
  the number of actions taken before the state (d = 0: the first action). Also per depth: the
  uniform sampler's feasible share and its no-progress share (successors whose heuristic
  equals the parent's: reconfiguration's stand-in where dead ends do not exist).
- ``uniform_success_by_budget``: one search per instance at the largest budget gives the
  success at every smaller count budget exactly (a count-budgeted search is a prefix of a
  longer one with the same rng).
- At the configured budget (the evaluation's searches, rng seeded as the evaluator seeds
  them): ``uniform_success_rate``, ``off_on_ratio`` (pooled n_off / n_on over successful
  searches, the training data's split) and ``mean_tree_size``, and the failure anatomy of
  failed searches: the share of their sampled actions spent at dead-end states
  (``failed_budget_below_dead_ends``), infeasible at live states
  (``failed_budget_infeasible_at_live``) and feasible at live states
  (``failed_budget_feasible_at_live``).
- With ``diagnose.checkpoint`` (a learned sampler's ``epoch_XXX.pt``, or sir's ``sir.pt``): the same search
  anatomy for it (``learned``), and per depth, at the same rollout states, the share of its
  samples that are feasible and the share of those that are dead ends, beside uniform's.
  ``no_progress_by_depth`` holds each sampler's no-progress share per depth side by side.
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, cast

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from gandi.config.schema import register_schema
from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.io import atomic_write_json
from gandi.core.rng import Streams
from gandi.core.stats import wilson_interval
from gandi.evaluate.trials import TrialSetup
from gandi.learn.checkpoint import UnreadableCheckpoint
from gandi.learn.registry import model_spec
from gandi.plan.domains import PLANNING_DOMAINS, make_planning_domain
from gandi.plan.instances import InstanceStore
from gandi.plan.samplers import Sampler, domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings, SearchResult
from gandi.plan.solvability import SolvabilityOracle, SolverSettings
from gandi.report.diagnose_figure import diagnostics_figure
from gandi.report.sweep_report import save_figure
from gandi.run.cli import one_line_errors
from gandi.run.planning import instance_dir
from gandi_tasks.base import PlanningDomain

log = logging.getLogger("gandi.diagnose")


@dataclass(frozen=True)
class DiagnoseSettings:
    instances: int
    seed_start: int
    budgets: list[int]  # count budgets for uniform_success_by_budget (the configured one included)
    draws_per_state: int  # actions each sampler draws at a rollout state
    classify_per_state: int  # of their feasible ones, how many are judged live or dead
    max_depth: int  # rollout states deeper than this are not measured
    solver_samples: int
    checkpoint: str | None

    @classmethod
    def from_cfg(cls, cfg: DictConfig, configured_budget: int) -> DiagnoseSettings:
        d = cfg.diagnose  # its numbers' ranges were checked with the config's (gandi.config.inputs)
        budgets = (
            [max(1, round(configured_budget * f)) for f in (0.25, 0.5, 1, 2, 4)]
            if d.budgets is None
            else list(d.budgets)
        )
        checkpoint = None if d.checkpoint is None else str(d.checkpoint)
        if checkpoint is not None and not Path(checkpoint).is_file():
            raise ConfigError(f"diagnose.checkpoint: no such file (got {checkpoint!r})")
        return cls(
            int(d.instances),
            int(d.seed_start),
            sorted(set(budgets) | {configured_budget}),
            int(d.draws_per_state),
            int(d.classify_per_state),
            int(d.max_depth),
            int(d.solver_samples),
            checkpoint,
        )


@dataclass
class DepthCounts:
    """One sampler's actions at the rollout states of one depth."""

    states: int = 0
    draws: int = 0
    feasible: int = 0
    no_progress: int = 0
    classified: int = 0
    dead_ends: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            **asdict(self),
            "feasible_fraction": _share(self.feasible, self.draws),
            "dead_end_fraction": _share(self.dead_ends, self.classified),
            "no_progress_fraction": _share(self.no_progress, self.feasible),
        }


@dataclass
class TreeAnatomy:
    """Where the sampled actions of failed searches went, and the data successful ones yield."""

    searches: int = 0
    successes: int = 0
    n_on: int = 0
    n_off: int = 0
    tree_nodes: int = 0
    failed_samples: int = 0
    at_dead_ends: int = 0
    infeasible_at_live: int = 0
    feasible_at_live: int = 0
    no_progress_at_live: int = 0

    def add_success(self, result: SearchResult) -> None:
        self.searches += 1
        self.successes += 1
        self.tree_nodes += len(result.nodes)
        self.n_on += len(result.path) - 1
        self.n_off += len(result.nodes) - len(result.path)

    def to_dict(self) -> dict[str, Any]:
        low, high = wilson_interval(self.successes, self.searches)
        return {
            "success_rate": _share(self.successes, self.searches),
            "ci95": [low, high],
            "instances": self.searches,
            "successes": self.successes,
            "off_on_ratio": _share(self.n_off, self.n_on),
            "n_on": self.n_on,
            "n_off": self.n_off,
            "mean_tree_size": self.tree_nodes / max(self.searches, 1),
            "failed_searches": self.searches - self.successes,
            "failed_samples": self.failed_samples,
            "failed_budget_below_dead_ends": _share(self.at_dead_ends, self.failed_samples),
            "failed_budget_infeasible_at_live": _share(self.infeasible_at_live, self.failed_samples),
            "failed_budget_feasible_at_live": _share(self.feasible_at_live, self.failed_samples),
            "failed_budget_no_progress_at_live": _share(self.no_progress_at_live, self.failed_samples),
        }


def _share(part: int, whole: int) -> float | None:
    return part / whole if whole else None


def add_failed_tree(anatomy: TreeAnatomy, result: SearchResult, k: int, live: Any) -> None:
    """Charge each expanded node's k samples per expansion to its state's kind.

    ``live(state)`` decides solvability; a node under a dead end is a dead end without asking.
    Node ids grow with creation, so parents are decided before their children.
    """
    anatomy.searches += 1
    anatomy.tree_nodes += len(result.nodes)
    children: dict[int, list[int]] = {}
    for n in result.nodes[1:]:
        children.setdefault(cast(int, n.parent), []).append(n.id)  # only the root has no parent
    dead: dict[int, bool] = {}
    for n in result.nodes:
        if n.expansions == 0:
            continue
        dead[n.id] = (n.parent is not None and dead.get(n.parent, False)) or not live(n.state)
        samples = n.expansions * k
        anatomy.failed_samples += samples
        if dead[n.id]:
            anatomy.at_dead_ends += samples
            continue
        kids = children.get(n.id, [])
        anatomy.feasible_at_live += len(kids)
        anatomy.infeasible_at_live += samples - len(kids)
        anatomy.no_progress_at_live += sum(result.nodes[c].h == n.h for c in kids)


def rollout_depths(
    domain: PlanningDomain,
    instance: Any,
    seed: int,
    samplers: dict[str, Sampler],
    oracle: SolvabilityOracle,
    settings: DiagnoseSettings,
    rngs: dict[str, np.random.Generator],
    counts: dict[str, list[DepthCounts]],
) -> None:
    """One uniform rollout through live states; at each, every sampler's draws are judged.

    Each sampler draws from its own rng, and the rollout steps with uniform's, so the uniform
    numbers are the same whether or not a learned sampler is measured beside it."""
    state = domain.initial_state(instance)
    for depth in range(settings.max_depth):
        if domain.is_goal(instance, state):
            return
        context = domain.context(instance, state)
        h = domain.heuristic(instance, state)
        next_states: list[Any] = []
        for name, sampler in samplers.items():
            c = _at_depth(counts[name], depth)
            c.states += 1
            actions = sampler.sample(context, settings.draws_per_state, rngs[name])
            feasible = [t.state for t in domain.step_many(instance, state, actions) if t.feasible]
            c.draws += len(actions)
            c.feasible += len(feasible)
            c.no_progress += sum(domain.heuristic(instance, s) == h for s in feasible)
            judged = feasible[: settings.classify_per_state]
            verdicts = [oracle.solvable(instance, seed, s) for s in judged]
            c.classified += len(judged)
            c.dead_ends += sum(not v for v in verdicts)
            if name == "uniform":
                next_states = [s for s, v in zip(judged, verdicts) if v]
        if not next_states:
            return
        state = next_states[int(rngs["uniform"].integers(len(next_states)))]


def _at_depth(per_depth: list[DepthCounts], depth: int) -> DepthCounts:
    while len(per_depth) <= depth:
        per_depth.append(DepthCounts())
    return per_depth[depth]


def success_by_budget(samples_to_goal: list[int | None], budgets: Iterable[int], k: int) -> list[dict[str, Any]]:
    """Success at each count budget from searches at the largest: a budget b allows an
    expansion while fewer than b actions were sampled, so a search whose goal came after S
    samples succeeds under b iff S - k < b."""
    n = len(samples_to_goal)
    rows = []
    for b in budgets:
        solved = sum(s is not None and s - k < b for s in samples_to_goal)
        low, high = wilson_interval(solved, n)
        rows.append(
            {
                "max_samples": b,
                "successes": solved,
                "instances": n,
                "rate": solved / n,
                "ci95_low": low,
                "ci95_high": high,
            }
        )
    return rows


def diagnose(run: RunSettings, settings: DiagnoseSettings) -> dict[str, Any]:
    """All measurements of the module docstring, for the run's domain, planner and (with
    ``settings.checkpoint``) learned sampler."""
    domain = make_planning_domain(run.domain)
    learned: dict[str, Callable[[], Sampler]] = {}
    if settings.checkpoint is not None:
        model = model_spec(run.model)
        try:
            loaded = model.load_sampler(settings.checkpoint, run.device)
        except UnreadableCheckpoint as e:  # the user's file: no run folder to recover
            raise CheckpointError(f"diagnose.checkpoint: not a readable checkpoint ({e.reason}) (got {e.path})") from e
        except CheckpointError as e:
            raise CheckpointError(f"diagnose.checkpoint: {e}") from e
        check_checkpoint_fits(settings.checkpoint, loaded, domain, model.fitted_width(domain, run.learn.options))
        setup = TrialSetup.for_run(run, run.planned, None)
        learned[run.model] = lambda: model.plan_with(domain, loaded, setup)
    out = measure(domain, InstanceStore(domain, instance_dir(run)).get, run.planned, settings, learned, run.seed)
    out["domain"] = domain.name
    if settings.checkpoint is not None:
        out["learned"]["checkpoint"] = settings.checkpoint
    return out


def check_checkpoint_fits(path: str, loaded: Any, domain: PlanningDomain, action_columns: int | None) -> None:
    """Refuse a sampler checkpoint made for other contexts or actions than ``domain``'s (a toy
    checkpoint on bin packing, an omega-context one on state contexts)."""
    got = (tuple(loaded.context_shape), int(loaded.scaler.dim))
    want = (tuple(domain.context_shape), len(domain.action_low) if action_columns is None else action_columns)
    if got != want:
        raise CheckpointError(
            f"diagnose.checkpoint: made for contexts of shape {got[0]} and {got[1]} action columns, where "
            f"{domain.name} with these settings has {want[0]} and {want[1]} (got {path!r})"
        )


def diagnose_settings(cfg: DictConfig) -> tuple[RunSettings, DiagnoseSettings]:
    """The composed config as the run's and the diagnostics' settings, checked."""
    validate(cfg)
    if cfg.domain.name not in PLANNING_DOMAINS:
        raise ConfigError(
            f"domain.name: not a planning domain; gandi.diagnose takes "
            f"{', '.join(PLANNING_DOMAINS)} (got {cfg.domain.name!r})"
        )
    run = RunSettings.from_config(cfg)
    budget = run.planned.budget
    if budget.max_samples is None or budget.seconds is not None:
        raise ConfigError(
            f"planner.budget: gandi.diagnose needs a count budget, planner.budget.max_samples set "
            f"and planner.budget.seconds=null (got max_samples={budget.max_samples}, "
            f"seconds={budget.seconds})"
        )
    settings = DiagnoseSettings.from_cfg(cfg, int(budget.max_samples))
    if settings.checkpoint is not None and not model_spec(run.model).trained:
        raise ConfigError(
            f"model: diagnose.checkpoint is set, so model= must name the trained sampler it holds (got {run.model!r})"
        )
    return run, settings


def solver_settings(planner: PlannerSettings, max_samples: int) -> SolverSettings:
    """The solver searches as the planner does, but always backtracks: a strict depth-first
    search would make its verdicts hang on its first descent (then dfs, penalty 1)."""
    if planner.policy == "dfs_strict" or (planner.policy == "dfs" and planner.reconsider_penalty <= 0):
        return SolverSettings("dfs", planner.k, 1.0, max_samples)
    return SolverSettings(planner.policy, planner.k, planner.reconsider_penalty, max_samples)


def measure(
    domain: PlanningDomain,
    make_instance: Callable[[int], Any],
    planner: PlannerSettings,
    settings: DiagnoseSettings,
    learned: dict[str, Callable[[], Sampler]],
    run_seed: int,
) -> dict[str, Any]:
    """The measurements on ``settings.instances`` instances; ``learned`` maps at most one
    sampler name to a maker of fresh samplers (a fresh buffer per search, as in evaluation)."""
    if len(learned) > 1:
        raise ValueError("measure takes at most one learned sampler")
    uniform = domain_uniform_sampler(domain)
    fresh: dict[str, Callable[[], Sampler]] = {"uniform": lambda: uniform, **learned}
    samplers = {name: make() for name, make in fresh.items()}  # for the rollouts
    oracle = SolvabilityOracle(domain, uniform, solver_settings(planner, settings.solver_samples), seed=run_seed)
    by_depth: dict[str, list[DepthCounts]] = {name: [] for name in fresh}
    anatomy = {name: TreeAnatomy() for name in fresh}
    samples_to_goal: list[int | None] = []
    longest = planner.with_budget(Budget(max_samples=settings.budgets[-1]))
    t0 = time.perf_counter()
    for i, seed in enumerate(range(settings.seed_start, settings.seed_start + settings.instances)):
        instance = make_instance(seed)
        live = functools.partial(oracle.solvable, instance, seed)
        for name, make in fresh.items():
            result = planner.plan(domain, instance, make(), Streams(run_seed).planner(seed))
            if result.success:
                anatomy[name].add_success(result)
            else:
                add_failed_tree(anatomy[name], result, planner.k, live)
        result = longest.plan(domain, instance, uniform, Streams(run_seed).planner(seed))
        samples_to_goal.append(result.stats.sampled_actions if result.success else None)
        rngs = {name: Streams(run_seed).rollout(seed, index) for index, name in enumerate(samplers)}
        rollout_depths(domain, instance, seed, samplers, oracle, settings, rngs, by_depth)
        log.info(
            "diagnose: %d/%d instances, uniform solved %d, %d solver questions (%d dead ends), %.1f s/instance",
            i + 1,
            settings.instances,
            anatomy["uniform"].successes,
            oracle.counts.questions,
            oracle.counts.dead_ends,
            (time.perf_counter() - t0) / (i + 1),
        )
    uniform_anatomy = anatomy["uniform"].to_dict()
    uniform_depths = [c.to_dict() for c in by_depth["uniform"]]
    out: dict[str, Any] = {
        "domain": domain.name,
        "instances": settings.instances,
        "seed_start": settings.seed_start,
        "planner": {
            "policy": planner.policy,
            "k": planner.k,
            "reconsider_penalty": planner.reconsider_penalty,
            "max_samples": planner.budget.max_samples,
        },
        "solver": oracle.describe(),
        "dead_end_fraction_by_depth": [c["dead_end_fraction"] for c in uniform_depths],
        "no_progress_fraction_by_depth": [c["no_progress_fraction"] for c in uniform_depths],
        "uniform_feasible_fraction_by_depth": [c["feasible_fraction"] for c in uniform_depths],
        "by_depth": {name: [c.to_dict() for c in per_depth] for name, per_depth in by_depth.items()},
        "no_progress_by_depth": {
            name: [c.to_dict()["no_progress_fraction"] for c in per_depth] for name, per_depth in by_depth.items()
        },
        "uniform_success_by_budget": success_by_budget(samples_to_goal, settings.budgets, planner.k),
        "uniform_success_rate": uniform_anatomy["success_rate"],
        "uniform_ci95": uniform_anatomy["ci95"],
        "uniform_instances": settings.instances,
        **{
            key: uniform_anatomy[key]
            for key in (
                "off_on_ratio",
                "n_on",
                "n_off",
                "mean_tree_size",
                "failed_searches",
                "failed_budget_below_dead_ends",
                "failed_budget_infeasible_at_live",
                "failed_budget_feasible_at_live",
                "failed_budget_no_progress_at_live",
            )
        },
        "settings": {
            "draws_per_state": settings.draws_per_state,
            "classify_per_state": settings.classify_per_state,
            "max_depth": settings.max_depth,
            "budgets": settings.budgets,
        },
    }
    for name in learned:
        out["learned"] = {"model": name, **anatomy[name].to_dict()}
    out["seconds"] = round(time.perf_counter() - t0, 2)
    return out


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
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def run(cfg: DictConfig, workdir: Path) -> dict[str, Any]:
    path = workdir / "diagnostics.json"
    if path.exists() and not cfg.overwrite:
        raise ConfigError(f"{path}: exists; choose another hydra.run.dir, or pass overwrite=true to replace it")
    out = diagnose(*diagnose_settings(cfg))
    atomic_write_json(path, out)
    save_figure(diagnostics_figure(out), workdir / "diagnostics.png")
    log.info("\n%s", format_table(out))
    log.info("wrote %s", path)
    return out


register_schema()  # before Hydra composes: the presets name the schema


@hydra.main(version_base="1.3", config_path="pkg://gandi_conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))

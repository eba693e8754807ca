"""The report's samples figure: one instance (an episode of the experience cache), one context
(the episode's root context), N_SAMPLES generated actions per model over the instance's
on-target actions, drawn as the job's domain lays it out (its spec's ``layout``, ``gandi_tasks.figure``:
which action columns, the axes, the scene behind them, the episode to show); a domain without
a layout gets plain scatters of consecutive action columns over the checkpoint's action box."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from omegaconf import OmegaConf

from gandi.config.identity import migrated
from gandi.core.errors import ConfigError
from gandi.core.plots import Figure, plt
from gandi.learn.registry import DEFAULT_FAMILY, model_spec
from gandi.learn.training.callbacks import epoch_checkpoint_name
from gandi.plan.domains import domain_spec, is_planned, make_planning_domain
from gandi.plan.experience import Episode, ExperienceCache, ExperienceError
from gandi.plan.samplers import learned_actions
from gandi.report.scenes import draw_scene
from gandi.report.sweep_results import FinishedJob, ReportError
from gandi_tasks.base import PlanningDomain
from gandi_tasks.figure import FigureInstance, SampleLayout, SampleView

N_SAMPLES = 1000


@dataclass(frozen=True)
class SampleInstance:
    """The instance the samples figure shows."""

    domain: str  # results.json's domain
    episode: Episode  # its episode in the experience cache (the solution found by the uniform sampler)
    context: np.ndarray  # what every generator is conditioned on: the episode's root context
    on_actions: np.ndarray  # on-target actions of the episodes with this omega, as the planner stored them
    planning: PlanningDomain | None = None  # built from the first job's config_resolved.yaml, if it has one

    @property
    def figure_instance(self) -> FigureInstance:
        """The plain values a layout's scenes and description read."""
        e = self.episode
        return FigureInstance(e.omega, self.context, e.on_contexts, e.on_actions)


@dataclass(frozen=True)
class SamplePanel:
    """One model's column of the figure."""

    model: str
    job: FinishedJob
    samples: np.ndarray  # (N_SAMPLES, generator action dim), generated for the instance's context
    targets: np.ndarray  # the instance's on-target actions in the generator's columns
    low: np.ndarray  # the checkpoint's action box
    high: np.ndarray


def generic_layout(action_dim: int) -> SampleLayout:
    """Plain scatters of action columns (0, 1), (2, 3), ... over the action box."""
    pairs = [(i, i + 1) for i in range(0, action_dim - 1, 2)]
    if action_dim % 2:
        pairs.append((action_dim - 2, action_dim - 1) if action_dim > 1 else (0, 0))
    views = tuple(
        SampleView(f"action {i} against {j}", (i, j), (f"action {i}", f"action {j}"), equal_aspect=False)
        for i, j in pairs
    )
    return SampleLayout(views, lambda instance: f"omega of {np.asarray(instance.omega).size} values")


def domain_layout(domain: PlanningDomain | None) -> SampleLayout | None:
    """The layout ``domain``'s spec gives (``DomainSpec.layout``), or None for no domain or one without a layout."""
    make = None if domain is None else domain_spec(domain.name).layout
    return None if make is None else make(domain)


def sample_layout(planning: PlanningDomain | None, action_dim: int) -> SampleLayout:
    """The layout of the job's ``planning`` domain, or the generic one when it offers none (or
    there is no domain: a job folder without config_resolved.yaml, or the generator's action
    has fewer columns than the layout plots)."""
    layout = domain_layout(planning)
    if layout is None or any(max(v.columns) >= action_dim for v in layout.views):
        return generic_layout(action_dim)
    return layout


def pick_sample_job(jobs: Sequence[FinishedJob], model: str, episodes: int | None) -> FinishedJob | None:
    """The finished ``model`` job with the most episodes (or exactly ``episodes``); lowest seed on a tie."""
    candidates = [
        j for j in jobs if j.results["model"] == model and (episodes is None or int(j.results["episodes"]) == episodes)
    ]
    if not candidates:
        return None
    return max(candidates, key=lambda j: (int(j.results["episodes"]), -int(j.results["seed"]), j.folder.name))


def chosen_checkpoint(job: FinishedJob, own_file: str | None = None) -> Path:
    """The checkpoint the job's evaluation planned with: the model's own file, or the chosen epoch's."""
    if own_file is not None:
        return job.folder / "checkpoints" / own_file
    epoch = job.results.get("chosen_epoch")
    if epoch is None:
        raise ReportError(f"{job.folder / 'results.json'}: no chosen_epoch, so no checkpoint to sample from")
    return job.folder / "checkpoints" / epoch_checkpoint_name(int(epoch))


def job_domain(job: FinishedJob) -> PlanningDomain | None:
    """The job's planning domain, built from its config_resolved.yaml (None when the folder has
    no such file or its domain is not a planning domain)."""
    path = job.folder / "config_resolved.yaml"
    if not path.is_file():
        return None
    try:
        config = migrated(cast(dict[str, Any], OmegaConf.to_container(OmegaConf.load(path), resolve=True)))
        if not is_planned(config["domain"]["name"]):
            return None
        return make_planning_domain(config["domain"])
    except ConfigError as e:
        raise ReportError(f"{path}: {e}") from e
    except Exception as e:  # YAML or OmegaConf errors, a missing key
        raise ReportError(f"{path}: not a job config with a domain: {e}") from e


def cache_episodes(job: FinishedJob) -> list[Episode]:
    """Every episode listed in the manifest of the job's experience cache, each checked against its hash."""
    cache = (job.results.get("experience") or {}).get("cache")
    if cache is None:
        raise ReportError(f"{job.folder / 'results.json'}: no experience.cache, so no on-target data")
    try:
        experience = ExperienceCache.open(cache)
        return experience.load(experience.n_success)  # checked against the recorded hashes
    except ExperienceError as e:
        raise ReportError(f"experience cache of {job.folder.name}: {e}") from e


def choose_episode(
    episodes: Sequence[Episode], prefer: Callable[[np.ndarray], bool] | None, episode_seed: int | None, source: Path
) -> Episode:
    """The episode with seed ``episode_seed`` when given; otherwise the first whose omega
    ``prefer`` accepts (the layout's ``prefer_episode``; a small sweep may have none: then the
    first, and the figure's title says which), and without ``prefer`` the first episode."""
    if not episodes:
        raise ReportError(f"{source}: this experience cache holds no episodes")
    if episode_seed is not None:
        for e in episodes:
            if e.seed == episode_seed:
                return e
        seeds = [e.seed for e in episodes]
        shown = ", ".join(map(str, seeds[:20])) + (", ..." if len(seeds) > 20 else "")
        raise ReportError(f"{source}: no episode with seed {episode_seed}; the cache holds seeds {shown}")
    if prefer is not None:
        for e in episodes:
            if prefer(e.omega):
                return e
    return episodes[0]


def root_context(episode: Episode, source: Path) -> np.ndarray:
    """The context of the episode's root state, which the first move of its solution was
    sampled for. A node stores its parent's context (``search.Node.context``) and the episode
    keeps the on-target edges in path order (node ids grow along the path), so this is
    ``on_contexts[0]``. Where the context is omega or the fixed obstacles, it equals every other
    context of the episode."""
    if len(episode.on_contexts) == 0:
        raise ReportError(f"{source}: episode seed {episode.seed} has no on-target actions, so no root context")
    return np.asarray(episode.on_contexts[0], dtype=np.float32)


def on_target_actions(episodes: Sequence[Episode], omega: np.ndarray) -> np.ndarray:
    """The on-target actions (as stored: the planner's columns) of every episode with this omega."""
    matching = [e.on_actions for e in episodes if np.array_equal(e.omega, omega)]
    return np.concatenate(matching) if matching else np.zeros((0, 0))


def plotted_actions(actions: np.ndarray, action_dim: int, domain: PlanningDomain | None) -> np.ndarray:
    """The columns of stored (planner) actions that the generator models: ``learned_actions``
    with the job's domain (a domain with ``n_choices`` drops its leading choice); without a domain,
    the last ``action_dim`` columns. Raises if they are not ``action_dim`` columns."""
    actions = np.asarray(actions, dtype=float)
    if actions.ndim != 2:
        raise ReportError(f"stored actions have shape {actions.shape}, expected (n, columns)")
    if domain is not None:
        learned = learned_actions(domain, actions)
    else:
        learned = actions[:, max(actions.shape[1] - action_dim, 0) :]
    if learned.shape[1] != action_dim:
        raise ReportError(
            f"stored actions have {actions.shape[1]} columns; the generator's {action_dim} are not among "
            f"them" + ("" if domain is None else f" (domain {domain.name})")
        )
    return learned


def sample_data(
    jobs: dict[str, FinishedJob], n_obj: int = 5, episode_seed: int | None = None
) -> tuple[SampleInstance, list[SamplePanel]]:
    """The instance (from the first job's experience cache: models of one sweep share it) and,
    per model, N_SAMPLES generated actions for its root context with its on-target actions.
    ``n_obj`` (the report's --n-obj) goes to the domain layout's ``prefer_episode``."""
    first = next(iter(jobs.values()))
    episodes = cache_episodes(first)
    source = Path(first.results["experience"]["cache"])
    planning = job_domain(first)
    layout = domain_layout(planning)
    prefer_episode = layout.prefer_episode if layout is not None else None
    prefer = None if prefer_episode is None else (lambda omega: prefer_episode(omega, n_obj))
    episode = choose_episode(episodes, prefer, episode_seed, source)
    context = root_context(episode, source)
    on_actions = on_target_actions(episodes, episode.omega)
    instance = SampleInstance(str(first.results["domain"]), episode, context, on_actions, planning)
    panels = []
    for model, job in jobs.items():
        spec = model_spec(model).of_family(job.results.get("family") or DEFAULT_FAMILY)
        path = chosen_checkpoint(job, spec.checkpoint)
        sampler = spec.load_sampler(str(path), "cpu")
        if context.shape != tuple(sampler.context_shape):
            raise ReportError(
                f"{path}: the generator takes contexts of shape {list(sampler.context_shape)}, "
                f"the episodes of {source} have {list(context.shape)}"
            )
        samples = sampler.sample(context, N_SAMPLES, np.random.default_rng(0))
        targets = plotted_actions(instance.on_actions, sampler.scaler.dim, job_domain(job))
        if layout is not None and layout.drawn is not None:
            samples, targets = layout.drawn(samples), layout.drawn(targets)
        panels.append(SamplePanel(model, job, samples, targets, sampler.scaler.low, sampler.scaler.high))
    return instance, panels


def view_limits(view: SampleView, panel: SamplePanel) -> tuple[tuple[float, float], tuple[float, float]]:
    if view.limits is not None:
        return view.limits
    i, j = view.columns
    return (float(panel.low[i]), float(panel.high[i])), (float(panel.low[j]), float(panel.high[j]))


def draw_view(ax: Any, view: SampleView, instance: SampleInstance, panel: SamplePanel, legend: bool) -> None:
    """One panel: the scene, the generated samples (blue) and the on-target actions (green)."""
    if view.scene is not None:
        draw_scene(ax, view.scene(instance.figure_instance))
    i, j = view.columns
    ax.scatter(
        panel.samples[:, i],
        panel.samples[:, j],
        s=4,
        alpha=0.4,
        c="tab:blue",
        linewidths=0,
        label="generated samples",
        zorder=2,
    )
    ax.scatter(
        panel.targets[:, i],
        panel.targets[:, j],
        s=14,
        c="tab:green",
        edgecolors="black",
        linewidths=0.4,
        label=view.target_label,
        zorder=5,
    )
    (x0, x1), (y0, y1) = view_limits(view, panel)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    if view.equal_aspect:
        ax.set_aspect("equal")
    ax.set_xlabel(view.labels[0])
    ax.set_ylabel(view.labels[1])
    r = panel.job.results
    title = f"{panel.model}, {r['episodes']} episodes (epoch {r['chosen_epoch']}): {view.title}"
    if view.note is not None:
        title += "\n" + view.note(panel.samples)
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=7)
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, markerscale=2)


PANEL_WIDTH = 4.4  # inches per model
LEGEND_WIDTH = 2.9  # inches for the legends on the right


def draw_samples(instance: SampleInstance, panels: Sequence[SamplePanel], layout: SampleLayout | None = None) -> Figure:
    """One column per model, one row per view of ``layout`` (default: ``sample_layout`` for the
    instance's domain); legends on the right."""
    if layout is None:
        layout = sample_layout(instance.planning, panels[0].samples.shape[1])
    heights = []
    for view in layout.views:
        (x0, x1), (y0, y1) = view_limits(view, panels[0])
        heights.append(float(np.clip((y1 - y0) / (x1 - x0), 0.25, 1.0)) if view.equal_aspect else 0.8)
    size = (PANEL_WIDTH * len(panels) + LEGEND_WIDTH, sum((PANEL_WIDTH - 0.8) * h + 0.8 for h in heights) + 0.3)
    fig, axes = plt.subplots(
        len(layout.views),
        len(panels),
        squeeze=False,
        dpi=120,
        layout="constrained",
        figsize=size,
        gridspec_kw={"height_ratios": heights},
    )
    for col, panel in enumerate(panels):
        for row, view in enumerate(layout.views):
            draw_view(axes[row, col], view, instance, panel, legend=col == len(panels) - 1)
    described = layout.describe(instance.figure_instance)
    fig.suptitle(
        f"{instance.domain}, instance seed {instance.episode.seed} ({described})\n"
        f"{N_SAMPLES} samples per model for the instance's root context",
        fontsize=9,
    )
    return fig


def samples_figure(jobs: dict[str, FinishedJob], n_obj: int = 5, episode_seed: int | None = None) -> Figure:
    """The samples figure for the gan/gandi ``jobs`` (by model) on one instance of their domain."""
    return draw_samples(*sample_data(jobs, n_obj, episode_seed))

"""The report's samples figure: one instance (an episode of the experience cache), one context
(the episode's root context), N_SAMPLES generated actions per model over the instance's
on-target actions, drawn per domain (SAMPLE_LAYOUTS: which action columns, the axes, the scene
behind them); unknown domains get plain scatters of consecutive action columns over the
checkpoint's action box."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from omegaconf import OmegaConf

from gandi.callbacks import epoch_checkpoint_name
from gandi.domains import PLANNING_DOMAINS, make_planning_domain
from gandi.errors import ConfigError
from gandi.experience import Episode, ExperienceCache, ExperienceError
from gandi.models import model_spec
from gandi.plots import plt
from gandi.samplers import learned_actions
from gandi.sweep_results import FinishedJob, ReportError
from tasks.base import PlanningDomain

N_SAMPLES = 1000


@dataclass(frozen=True)
class SampleInstance:
    """The instance the samples figure shows."""

    domain: str  # results.json's domain
    episode: Episode  # its episode in the experience cache (the solution found by the uniform sampler)
    context: np.ndarray  # what every generator is conditioned on: the episode's root context
    on_actions: np.ndarray  # on-target actions of the episodes with this omega, as the planner stored them
    planning: PlanningDomain | None = None  # built from the first job's config_resolved.yaml, if it has one


@dataclass(frozen=True)
class SamplePanel:
    """One model's column of the figure."""

    model: str
    job: FinishedJob
    samples: np.ndarray  # (N_SAMPLES, generator action dim), generated for the instance's context
    targets: np.ndarray  # the instance's on-target actions in the generator's columns
    low: np.ndarray  # the checkpoint's action box
    high: np.ndarray


@dataclass(frozen=True)
class SampleView:
    """One row of the figure: two columns of the generated action over a drawing of the scene."""

    title: str
    columns: tuple[int, int]  # into the generator's action
    labels: tuple[str, str]
    limits: tuple[tuple[float, float], tuple[float, float]] | None = None  # None: the checkpoint's action box
    scene: Callable[[Any, SampleInstance], None] | None = None  # draws the background into the axes
    note: Callable[[np.ndarray], str] | None = None  # a line under the panel title, from the samples
    target_label: str = "on-target actions"
    equal_aspect: bool = True


@dataclass(frozen=True)
class SampleLayout:
    views: tuple[SampleView, ...]
    describe: Callable[[SampleInstance], str]  # the instance, for the figure title


def _bin_packing_layout(domain: PlanningDomain | None) -> SampleLayout:
    """The placements over the job's bin (the default geometry for a job without a config)."""
    from tasks import bin_packing as bp
    from tasks import scenes

    geometry = domain.geometry if isinstance(domain, bp.BinPacking) else bp.DEFAULT_GEOMETRY
    low, high = geometry.region_low, geometry.region_high
    pad = bp.WALL_MARGIN + bp.WALL_THICKNESS + 0.01
    limits = ((low[0] - pad, high[0] + pad), (-0.02, high[1] + bp.WALL_THICKNESS + 0.01))
    view = SampleView("placements", (0, 1), ("x [m]", "y [m]"), limits,
                      lambda ax, instance: scenes.draw_bin_packing_scene(ax, geometry),
                      target_label="on-target placements (episodes with this omega)")
    return SampleLayout((view,), lambda i: f"omega = [n_obj {i.episode.omega[0]:.0f}, size {i.episode.omega[1]:.3f}]")


def _stow_layout() -> SampleLayout:
    from tasks import scenes
    from tasks import stow

    def obstacles(instance: SampleInstance) -> np.ndarray:
        return instance.context.reshape(-1, 2)  # the stow context is the obstacles' (x, y)

    pad = stow.WALL_MARGIN + stow.WALL_THICKNESS + 0.03
    placements = SampleView(
        "object placements", (0, 1), ("x [m]", "y [m]"),
        ((stow.REGION_LOW[0] - pad, stow.REGION_HIGH[0] + pad), (-0.03, stow.BIN_DEPTH + stow.WALL_THICKNESS + 0.02)),
        lambda ax, instance: scenes.draw_stow_bins(ax, obstacles(instance)), target_label="on-target placements")
    bases = SampleView(
        "base poses", (2, 3), ("base x [m]", "base y [m]"),
        ((stow.BASE_LOW[0] - 0.05, stow.BASE_HIGH[0] + 0.05), (stow.BASE_LOW[1] - 0.05, stow.BIN_DEPTH + 0.05)),
        lambda ax, instance: scenes.draw_stow_bases(ax, obstacles(instance)),
        note=lambda s: f"{scenes.stow_within_reach(s).mean():.0%} of the bases within IK reach of their placement",
        target_label="on-target base poses")
    return SampleLayout((placements, bases), lambda i: f"{len(obstacles(i))} obstacles")


def _reconfiguration_layout() -> SampleLayout:
    from tasks import reconfiguration as rc
    from tasks import scenes

    def scene(ax: Any, instance: SampleInstance) -> None:
        e = instance.episode
        full = e.on_actions.ndim == 2 and e.on_actions.shape[1] == 3  # (choice, x, y): the moves can be drawn
        moves = scenes.reconfiguration_moves(e.on_contexts, e.on_actions) if full else None
        scenes.draw_reconfiguration_scene(ax, instance.context, moves)

    pad = rc.WALL_MARGIN + rc.WALL_THICKNESS + 0.01
    limits = ((rc.REGION_LOW[0] - pad, rc.REGION_HIGH[0] + pad), (-0.02, rc.REGION_HIGH[1] + rc.WALL_THICKNESS + 0.01))
    view = SampleView("object placements", (0, 1), ("x [m]", "y [m]"), limits, scene, target_label="on-target placements (the solution's)")
    return SampleLayout((view,), lambda i: f"initial state; the solution has {len(i.episode.on_actions)} moves")


# domain name (results.json's "domain") -> its layout of the samples figure, given the job's
# planning domain (None without a config_resolved.yaml)
SAMPLE_LAYOUTS: dict[str, Callable[[PlanningDomain | None], SampleLayout]] = {
    "bin_packing": _bin_packing_layout, "stow": lambda domain: _stow_layout(),
    "reconfiguration": lambda domain: _reconfiguration_layout()}


def generic_layout(action_dim: int) -> SampleLayout:
    """Plain scatters of action columns (0, 1), (2, 3), ... over the action box."""
    pairs = [(i, i + 1) for i in range(0, action_dim - 1, 2)]
    if action_dim % 2:
        pairs.append((action_dim - 2, action_dim - 1) if action_dim > 1 else (0, 0))
    views = tuple(SampleView(f"action {i} against {j}", (i, j), (f"action {i}", f"action {j}"), equal_aspect=False)
                  for i, j in pairs)
    return SampleLayout(views, lambda instance: f"omega of {instance.episode.omega.size} values")


def sample_layout(domain: str, action_dim: int, planning: PlanningDomain | None = None) -> SampleLayout:
    """The domain's layout (for the job's ``planning`` domain where it matters: bin packing's
    geometry), or the generic one for an unknown domain (or a generator whose action has fewer
    columns than the layout plots)."""
    make = SAMPLE_LAYOUTS.get(domain)
    layout = make(planning) if make is not None else None
    if layout is None or any(max(v.columns) >= action_dim for v in layout.views):
        return generic_layout(action_dim)
    return layout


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


def job_domain(job: FinishedJob) -> PlanningDomain | None:
    """The job's planning domain, built from its config_resolved.yaml (None when the folder has
    no such file or its domain is not a planning domain)."""
    path = job.folder / "config_resolved.yaml"
    if not path.is_file():
        return None
    try:
        domain_cfg = OmegaConf.load(path).domain
        if domain_cfg.name not in PLANNING_DOMAINS:
            return None
        return make_planning_domain(domain_cfg)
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


def choose_episode(episodes: Sequence[Episode], domain: str, n_obj: int, episode_seed: int | None,
                   source: Path) -> Episode:
    """The episode with seed ``episode_seed`` when given; otherwise, for bin packing, the first
    with ``n_obj`` objects (omega = [n_obj, size]; a small sweep may have none: then the first,
    and the figure's title says which), and for every other domain the first episode."""
    if not episodes:
        raise ReportError(f"{source}: this experience cache holds no episodes")
    if episode_seed is not None:
        for e in episodes:
            if e.seed == episode_seed:
                return e
        seeds = [e.seed for e in episodes]
        shown = ", ".join(map(str, seeds[:20])) + (", ..." if len(seeds) > 20 else "")
        raise ReportError(f"{source}: no episode with seed {episode_seed}; the cache holds seeds {shown}")
    if domain == "bin_packing":
        for e in episodes:
            if int(round(float(e.omega[0]))) == n_obj:
                return e
    return episodes[0]


def root_context(episode: Episode, source: Path) -> np.ndarray:
    """The context of the episode's root state, which the first move of its solution was
    sampled for. A node stores its parent's context (``search.Node.context``) and the episode
    keeps the on-target edges in path order (node ids grow along the path), so this is
    ``on_contexts[0]``. For bin packing and stow it equals every other context of the episode."""
    if len(episode.on_contexts) == 0:
        raise ReportError(f"{source}: episode seed {episode.seed} has no on-target actions, so no root context")
    return np.asarray(episode.on_contexts[0], dtype=np.float32)


def on_target_actions(episodes: Sequence[Episode], omega: np.ndarray) -> np.ndarray:
    """The on-target actions (as stored: the planner's columns) of every episode with this omega."""
    matching = [e.on_actions for e in episodes if np.array_equal(e.omega, omega)]
    return np.concatenate(matching) if matching else np.zeros((0, 0))


def plotted_actions(actions: np.ndarray, action_dim: int, domain: PlanningDomain | None) -> np.ndarray:
    """The columns of stored (planner) actions that the generator models: ``learned_actions``
    with the job's domain (reconfiguration drops its leading obstacle choice); without a domain,
    the last ``action_dim`` columns. Raises if they are not ``action_dim`` columns."""
    actions = np.asarray(actions, dtype=float)
    if actions.ndim != 2:
        raise ReportError(f"stored actions have shape {actions.shape}, expected (n, columns)")
    if domain is not None:
        learned = learned_actions(domain, actions)
    else:
        learned = actions[:, max(actions.shape[1] - action_dim, 0):]
    if learned.shape[1] != action_dim:
        raise ReportError(f"stored actions have {actions.shape[1]} columns; the generator's {action_dim} are not among "
                          f"them" + ("" if domain is None else f" (domain {domain.name})"))
    return learned


def sample_data(jobs: dict[str, FinishedJob], n_obj: int = 5,
                episode_seed: int | None = None) -> tuple[SampleInstance, list[SamplePanel]]:
    """The instance (from the first job's experience cache: models of one sweep share it) and,
    per model, N_SAMPLES generated actions for its root context with its on-target actions."""
    first = next(iter(jobs.values()))
    episodes = cache_episodes(first)
    source = Path(first.results["experience"]["cache"])
    domain = str(first.results["domain"])
    episode = choose_episode(episodes, domain, n_obj, episode_seed, source)
    context = root_context(episode, source)
    instance = SampleInstance(domain, episode, context, on_target_actions(episodes, episode.omega), job_domain(first))
    panels = []
    for model, job in jobs.items():
        path = chosen_checkpoint(job)
        sampler = model_spec(model).load_sampler(path, "cpu")
        if context.shape != tuple(sampler.spec.context_shape):
            raise ReportError(f"{path}: the generator takes contexts of shape {list(sampler.spec.context_shape)}, "
                              f"the episodes of {source} have {list(context.shape)}")
        samples = sampler.sample(context, N_SAMPLES, np.random.default_rng(0))
        targets = plotted_actions(instance.on_actions, sampler.scaler.dim, job_domain(job))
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
        view.scene(ax, instance)
    i, j = view.columns
    ax.scatter(panel.samples[:, i], panel.samples[:, j], s=4, alpha=0.4, c="tab:blue", linewidths=0,
               label="generated samples", zorder=2)
    ax.scatter(panel.targets[:, i], panel.targets[:, j], s=14, c="tab:green", edgecolors="black", linewidths=0.4,
               label=view.target_label, zorder=5)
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


def draw_samples(instance: SampleInstance, panels: Sequence[SamplePanel]):
    """One column per model, one row per view of the domain's layout; legends on the right."""
    layout = sample_layout(instance.domain, panels[0].samples.shape[1], instance.planning)
    heights = []
    for view in layout.views:
        (x0, x1), (y0, y1) = view_limits(view, panels[0])
        heights.append(float(np.clip((y1 - y0) / (x1 - x0), 0.25, 1.0)) if view.equal_aspect else 0.8)
    size = (PANEL_WIDTH * len(panels) + LEGEND_WIDTH, sum((PANEL_WIDTH - 0.8) * h + 0.8 for h in heights) + 0.3)
    fig, axes = plt.subplots(len(layout.views), len(panels), squeeze=False, dpi=120, layout="constrained", figsize=size,
                             gridspec_kw={"height_ratios": heights})
    for col, panel in enumerate(panels):
        for row, view in enumerate(layout.views):
            draw_view(axes[row, col], view, instance, panel, legend=col == len(panels) - 1)
    fig.suptitle(f"{instance.domain}, instance seed {instance.episode.seed} ({layout.describe(instance)})\n"
                 f"{N_SAMPLES} samples per model for the instance's root context", fontsize=9)
    return fig


def samples_figure(jobs: dict[str, FinishedJob], n_obj: int = 5, episode_seed: int | None = None):
    """The samples figure for the gan/gandi ``jobs`` (by model) on one instance of their domain."""
    return draw_samples(*sample_data(jobs, n_obj, episode_seed))

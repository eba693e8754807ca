"""How the report's samples figure shows each domain: which columns of the generated action each
row of the figure plots, over which axes, with which scene behind them (gandi/report/scenes.py draws
the scenes), what the title says about the instance, and which episode to show.

``LAYOUTS`` maps a domain's name to its layout, as ``gandi.plan.domains`` maps names to domains;
gandi.report.sample_figure loads the data and draws, and falls back to plain scatters for a
domain without a layout. The domains know nothing of their drawing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gandi.report import scenes
from gandi_tasks import bin_packing as bp
from gandi_tasks import reconfiguration as rc
from gandi_tasks import stow
from gandi_tasks.base import PlanningDomain
from gandi_tasks.bin_packing import BinGeometry

Limits = tuple[tuple[float, float], tuple[float, float]]  # (x0, x1), (y0, y1)


@dataclass(frozen=True)
class FigureInstance:
    """The instance the samples figure shows: one episode of the experience cache."""

    omega: np.ndarray  # the instance parameters, as the episode stores them
    context: np.ndarray  # the episode's root context, which every generator is conditioned on
    on_contexts: np.ndarray  # the episode's on-target edges in path order: the context each action was drawn in
    on_actions: np.ndarray  # and the action, as the planner stored it (with a leading choice column if any)


@dataclass(frozen=True)
class SampleView:
    """One row of the figure: two columns of the generated action over a drawing of the scene."""

    title: str
    columns: tuple[int, int]  # into the generator's action
    labels: tuple[str, str]
    limits: Limits | None = None  # None: the checkpoint's action box
    scene: Callable[[Any, FigureInstance], None] | None = None  # draws the background into the matplotlib axes
    note: Callable[[np.ndarray], str] | None = None  # a line under the panel title, from the samples
    target_label: str = "on-target actions"
    equal_aspect: bool = True


@dataclass(frozen=True)
class SampleLayout:
    """The figure's rows, the instance's description in its title and the episode it prefers."""

    views: tuple[SampleView, ...]
    describe: Callable[[FigureInstance], str]
    # (omega, the report's --n-obj) -> whether to show this episode; the figure shows the first
    # episode it accepts, or the cache's first when it accepts none or is None
    prefer_episode: Callable[[np.ndarray, int], bool] | None = None
    # the generator's actions as the views draw them (stow's relative frame: with the absolute
    # base), applied to samples and on-target actions alike; None draws them as generated
    drawn: Callable[[np.ndarray], np.ndarray] | None = None


# ---------------------------------------------------------------- the domains' layouts


def bin_packing_layout(geometry: BinGeometry) -> SampleLayout:
    """The placements over the bin of ``geometry``; the episode shown has the report's n_obj
    objects (omega = [n_obj, size])."""

    def scene(ax: Any, instance: FigureInstance) -> None:
        scenes.draw_bin_packing_scene(ax, geometry)

    low, high = geometry.region_low, geometry.region_high
    pad = bp.WALL_MARGIN + bp.WALL_THICKNESS + 0.01
    limits = ((float(low[0] - pad), float(high[0] + pad)), (-0.02, float(high[1] + bp.WALL_THICKNESS + 0.01)))
    view = SampleView(
        "placements",
        (0, 1),
        ("x [m]", "y [m]"),
        limits,
        scene,
        target_label="on-target placements (episodes with this omega)",
    )
    return SampleLayout(
        (view,),
        lambda i: f"omega = [n_obj {i.omega[0]:.0f}, size {i.omega[1]:.3f}]",
        prefer_episode=lambda omega, n_obj: int(round(float(omega[0]))) == n_obj,
    )


def stow_layout(obstacle_size: float = 0.05, base_frame: str = "absolute") -> SampleLayout:
    """Two rows: the object placements over the three bins, the base poses in front of them
    (obstacles drawn as squares of side ``obstacle_size``); actions of the relative
    ``base_frame`` are drawn with their absolute base."""

    def obstacles(instance: FigureInstance) -> np.ndarray:
        return stow.context_obstacles(instance.context)  # either context kind starts with the obstacles' (x, y)

    def bins(ax: Any, instance: FigureInstance) -> None:
        scenes.draw_stow_bins(ax, obstacles(instance), obstacle_size)

    def bases(ax: Any, instance: FigureInstance) -> None:
        scenes.draw_stow_bases(ax, obstacles(instance), obstacle_size)

    def reach(samples: np.ndarray) -> str:
        return f"{scenes.stow_within_reach(samples).mean():.0%} of the bases within IK reach of their placement"

    pad = stow.WALL_MARGIN + stow.WALL_THICKNESS + 0.03
    placements = SampleView(
        "object placements",
        (0, 1),
        ("x [m]", "y [m]"),
        (
            (float(stow.REGION_LOW[0] - pad), float(stow.REGION_HIGH[0] + pad)),
            (-0.03, float(stow.BIN_DEPTH + stow.WALL_THICKNESS + 0.02)),
        ),
        bins,
        target_label="on-target placements",
    )
    base_poses = SampleView(
        "base poses",
        (2, 3),
        ("base x [m]", "base y [m]"),
        (
            (float(stow.BASE_LOW[0] - 0.05), float(stow.BASE_HIGH[0] + 0.05)),
            (float(stow.BASE_LOW[1] - 0.05), float(stow.BIN_DEPTH + 0.05)),
        ),
        bases,
        note=reach,
        target_label="on-target base poses",
    )
    drawn = stow.absolute_bases if base_frame == "relative" else None
    return SampleLayout((placements, base_poses), lambda i: f"{len(obstacles(i))} obstacles", drawn=drawn)


def reconfiguration_layout() -> SampleLayout:
    """The placements over the bin in its initial state, with the solution's moves as arrows."""

    def scene(ax: Any, instance: FigureInstance) -> None:
        actions = np.asarray(instance.on_actions)
        full = actions.ndim == 2 and actions.shape[1] == 3  # (choice, x, y): the moves can be drawn
        moves = scenes.reconfiguration_moves(instance.on_contexts, actions) if full else None
        scenes.draw_reconfiguration_scene(ax, instance.context, moves)

    pad = rc.WALL_MARGIN + rc.WALL_THICKNESS + 0.01
    limits = (
        (float(rc.REGION_LOW[0] - pad), float(rc.REGION_HIGH[0] + pad)),
        (-0.02, float(rc.REGION_HIGH[1] + rc.WALL_THICKNESS + 0.01)),
    )
    view = SampleView(
        "object placements",
        (0, 1),
        ("x [m]", "y [m]"),
        limits,
        scene,
        target_label="on-target placements (the solution's)",
    )
    return SampleLayout((view,), lambda i: f"initial state; the solution has {len(i.on_actions)} moves")


# domain.name -> the layout of that domain, built from the domain's own values
LAYOUTS: dict[str, Callable[[Any], SampleLayout]] = {
    "bin_packing": lambda domain: bin_packing_layout(domain.geometry),
    "stow": lambda domain: stow_layout(domain.crowding.obstacle_size, domain.base_frame),
    "reconfiguration": lambda domain: reconfiguration_layout(),
}


def domain_layout(domain: PlanningDomain | None) -> SampleLayout | None:
    """The layout of ``domain`` (``LAYOUTS``), or None for no domain or one without a layout."""
    make = None if domain is None else LAYOUTS.get(domain.name)
    return None if make is None else make(domain)

"""The planning domains' scenes seen from above, drawn into matplotlib axes (behind the report's
samples figure; gandi/report/sample_layouts.py lays it out per domain): bins (placement region dashed,
walls dark grey), obstacles, the target and, for reconfiguration, the part of the empty bin
where the arm has no collision-free side grasp.

The geometry is read from the task modules (bin packing's from the domain's ``BinGeometry``);
nothing here changes them. The only function that runs pybullet is
``reconfiguration_unreachable`` (the reconfiguration world, ~5 s to build).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Rectangle

from gandi_tasks import bin_packing as bp
from gandi_tasks import reconfiguration as rc
from gandi_tasks import stow
from gandi_tasks.bin_packing import BinGeometry

WALL_COLOUR = "0.3"
REGION_COLOUR = "0.55"
OBSTACLE_STYLE = {"facecolor": "yellowgreen", "edgecolor": "darkgreen", "alpha": 0.75, "linewidth": 0.8}
TARGET_STYLE = {"facecolor": "darkorange", "edgecolor": "saddlebrown", "alpha": 0.85, "linewidth": 0.8}
UNREACHABLE_COLOUR = "0.8"


def draw_shelf(
    ax: Any,
    centre_x: float,
    region_half_width: float,
    depth: float,
    wall_margin: float,
    thickness: float,
    label: str | None = None,
) -> None:
    """One shelf bin open at the front (y = 0): the placement region dashed, the side and back
    walls (as ``pybullet_world.shelf_bin_parts`` builds them) filled."""
    inner = region_half_width + wall_margin
    t = thickness
    ax.add_patch(
        Rectangle(
            (centre_x - region_half_width, 0.0),
            2 * region_half_width,
            depth,
            fill=False,
            linestyle="--",
            linewidth=0.8,
            edgecolor=REGION_COLOUR,
            label=label,
            zorder=1,
        )
    )
    for corner, width, height in (
        ((centre_x - inner - t, 0.0), t, depth + t),
        ((centre_x + inner, 0.0), t, depth + t),
        ((centre_x - inner - t, depth), 2 * (inner + t), t),
    ):
        ax.add_patch(Rectangle(corner, width, height, facecolor=WALL_COLOUR, edgecolor="none", zorder=1))


def draw_squares(ax: Any, centres: np.ndarray, size: float, style: dict[str, Any], label: str | None) -> None:
    """Axis-aligned squares of side ``size`` at ``centres`` (k, 2); one legend entry for all."""
    for i, (x, y) in enumerate(np.asarray(centres, float).reshape(-1, 2)):
        ax.add_patch(
            Rectangle((x - size / 2, y - size / 2), size, size, label=label if i == 0 else None, zorder=3, **style)
        )


# ---------------------------------------------------------------- bin packing


def draw_bin_packing_scene(ax: Any, geometry: BinGeometry) -> None:
    """The bin packing shelf of ``geometry`` (its region centred on x = 0)."""

    draw_shelf(ax, 0.0, geometry.width / 2, geometry.depth, bp.WALL_MARGIN, bp.WALL_THICKNESS, label="placement region")


# ---------------------------------------------------------------- stow


def draw_stow_bins(ax: Any, obstacles: np.ndarray, obstacle_size: float = 0.05) -> None:
    """The three bins and the instance's obstacles ((n, 2) centres, squares of side ``obstacle_size``)."""

    for i, cx in enumerate(stow.BIN_CENTRES_X):
        draw_shelf(
            ax,
            cx,
            stow.BIN_HALF_WIDTH,
            stow.BIN_DEPTH,
            stow.WALL_MARGIN,
            stow.WALL_THICKNESS,
            label="placement regions" if i == 0 else None,
        )
    draw_squares(ax, obstacles, obstacle_size, OBSTACLE_STYLE, "obstacles")


def draw_stow_bases(ax: Any, obstacles: np.ndarray, obstacle_size: float = 0.05) -> None:
    """The bins and obstacles as in ``draw_stow_bins``, and the region the base is drawn from."""

    draw_stow_bins(ax, obstacles, obstacle_size)
    low, high = stow.BASE_LOW, stow.BASE_HIGH
    ax.add_patch(
        Rectangle(
            tuple(low),
            *(high - low),
            fill=False,
            linestyle=":",
            linewidth=1.0,
            edgecolor="0.3",
            label="base region",
            zorder=1,
        )
    )


def stow_within_reach(actions: np.ndarray) -> np.ndarray:
    """(k,) bools: the base of each stow action (object x, y, base x, y) lies where the arm's IK
    seed table covers the placement (offset at most SEED_TABLE_REACH, at least SEED_TABLE_MIN_DY
    ahead): a necessary condition for reaching it, geometry only (no IK, no collisions)."""

    offset = np.asarray(actions, float)[:, :2] - np.asarray(actions, float)[:, 2:4]
    return (np.hypot(offset[:, 0], offset[:, 1]) <= stow.SEED_TABLE_REACH) & (offset[:, 1] >= stow.SEED_TABLE_MIN_DY)


# ---------------------------------------------------------------- reconfiguration


@functools.lru_cache(maxsize=4)
def reconfiguration_unreachable(step: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the empty reconfiguration bin has no collision-free side grasp: the domain's own
    arm check (``fast_arm_check``: IK from the seed table, then the collision check against the
    bin and the arm itself) at the centres of a ``step`` grid (default: the seed table's 2.5 cm)
    over the obstacle centres' range. Returns the cell edges in x and y and a (ny, nx) bool mask
    (True: unreachable). Builds the reconfiguration world on first use (~5 s); the grid takes
    well under a second."""

    step = rc.SEED_GRID_STEP if step is None else float(step)
    half = rc.OBSTACLE_SIZE / 2
    xs = np.arange(rc.REGION_LOW[0] + half, rc.REGION_HIGH[0] - half + 1e-9, step)
    ys = np.arange(rc.REGION_LOW[1] + half, rc.REGION_HIGH[1] - half + 1e-9, step)
    world = rc.reconfiguration_world()
    world.pose_scene((), None)
    mask = np.array([[rc.fast_arm_check(world, float(x), float(y), None).reason is not None for x in xs] for y in ys])
    edges = lambda centres: np.concatenate([centres - step / 2, centres[-1:] + step / 2])  # noqa: E731
    return edges(xs), edges(ys), mask


def reconfiguration_moves(on_contexts: np.ndarray, on_actions: np.ndarray) -> np.ndarray:
    """(n, 2, 2) from-to (x, y) of the moves on a solution path: move i takes obstacle
    ``on_actions[i, 0]`` from where it stands in ``on_contexts[i]`` (the state it was sampled in)
    to ``on_actions[i, 1:]``."""
    contexts = np.asarray(on_contexts, float).reshape(len(on_contexts), -1, 2)
    actions = np.asarray(on_actions, float).reshape(len(on_actions), -1)
    if len(actions) == 0:
        return np.zeros((0, 2, 2))
    choices = actions[:, 0].astype(int)
    return np.stack([contexts[np.arange(len(actions)), choices], actions[:, 1:3]], axis=1)


def draw_reconfiguration_scene(
    ax: Any, context: np.ndarray, moves: np.ndarray | None = None, unreachable: bool = True
) -> None:
    """The bin, the grey region without a collision-free side grasp in the empty bin, the
    obstacles and the target as ``context`` ((6, 2): five obstacles, then the target) places
    them, and the ``moves`` of a solution (n, 2, 2) as numbered arrows."""

    if unreachable:
        x_edges, y_edges, mask = reconfiguration_unreachable()
        ax.pcolormesh(
            x_edges,
            y_edges,
            np.ma.masked_where(~mask, mask.astype(float)),
            cmap=ListedColormap([UNREACHABLE_COLOUR]),
            vmin=0.0,
            vmax=1.0,
            zorder=0,
            linewidth=0,
        )
        ax.add_patch(
            Rectangle(
                (0, 0),
                0,
                0,
                facecolor=UNREACHABLE_COLOUR,
                edgecolor="none",
                label="no collision-free side grasp (empty bin)",
            )
        )  # the legend entry
    half_width = float(rc.REGION_HIGH[0] - rc.REGION_LOW[0]) / 2
    draw_shelf(
        ax,
        float(rc.REGION_LOW[0] + half_width),
        half_width,
        float(rc.REGION_HIGH[1]),
        rc.WALL_MARGIN,
        rc.WALL_THICKNESS,
        label="placement region",
    )
    xy = np.asarray(context, float).reshape(-1, 2)
    draw_squares(ax, xy[: rc.N_OBSTACLES], rc.OBSTACLE_SIZE, OBSTACLE_STYLE, "obstacles (initial state)")
    draw_squares(ax, xy[rc.N_OBSTACLES :], rc.TARGET_SIZE, TARGET_STYLE, "target")
    moves = np.zeros((0, 2, 2)) if moves is None else np.asarray(moves, float)
    if len(moves):
        ax.plot([], [], color="0.15", linewidth=0.8, label="solution's moves, in order")  # the legend entry
    for i, (start, end) in enumerate(moves):
        ax.annotate(
            "",
            xy=tuple(end),
            xytext=tuple(start),
            zorder=4,
            arrowprops={"arrowstyle": "->", "color": "0.15", "linewidth": 0.8, "shrinkA": 0, "shrinkB": 2},
        )
        ax.annotate(str(i + 1), xy=tuple(end), xytext=(3, 3), textcoords="offset points", fontsize=7, zorder=5)

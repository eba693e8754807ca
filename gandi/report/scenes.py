"""A domain's scene seen from above, drawn into matplotlib axes behind the report's samples
figure: the shapes of ``gandi_tasks.figure`` (bins with their placement region dashed and walls
dark grey, obstacles, targets, a dotted region, grey cells, numbered moves), which each domain's
layout lists for an instance. Nothing here knows a domain.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Rectangle

from gandi_tasks.figure import Cells, Moves, Outline, Shape, Shelf, Squares

WALL_COLOUR = "0.3"
REGION_COLOUR = "0.55"
SQUARE_STYLES: dict[str, dict[str, Any]] = {
    "obstacle": {"facecolor": "yellowgreen", "edgecolor": "darkgreen", "alpha": 0.75, "linewidth": 0.8},
    "target": {"facecolor": "darkorange", "edgecolor": "saddlebrown", "alpha": 0.85, "linewidth": 0.8},
}
CELL_COLOUR = "0.8"


def draw_shelf(ax: Any, shelf: Shelf) -> None:
    """The placement region dashed, the walls filled (as ``pybullet_world.shelf_bin_parts`` builds them)."""
    half, depth, t = shelf.region_half_width, shelf.depth, shelf.thickness
    inner = half + shelf.wall_margin
    region = Rectangle((shelf.centre_x - half, 0.0), 2 * half, depth, fill=False, linestyle="--", linewidth=0.8)
    region.set(edgecolor=REGION_COLOUR, label=shelf.label, zorder=1)
    ax.add_patch(region)
    for corner, width, height in (
        ((shelf.centre_x - inner - t, 0.0), t, depth + t),
        ((shelf.centre_x + inner, 0.0), t, depth + t),
        ((shelf.centre_x - inner - t, depth), 2 * (inner + t), t),
    ):
        ax.add_patch(Rectangle(corner, width, height, facecolor=WALL_COLOUR, edgecolor="none", zorder=1))


def draw_squares(ax: Any, squares: Squares) -> None:
    size, style = squares.size, SQUARE_STYLES[squares.kind]
    for i, (x, y) in enumerate(np.asarray(squares.centres, float).reshape(-1, 2)):
        label = squares.label if i == 0 else None
        ax.add_patch(Rectangle((x - size / 2, y - size / 2), size, size, label=label, zorder=3, **style))


def draw_outline(ax: Any, outline: Outline) -> None:
    (x0, y0), (x1, y1) = outline.low, outline.high
    box = Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, linestyle=":", linewidth=1.0, edgecolor="0.3")
    box.set(label=outline.label, zorder=1)
    ax.add_patch(box)


def draw_cells(ax: Any, cells: Cells) -> None:
    mask = np.asarray(cells.mask, bool)
    masked = np.ma.masked_where(~mask, mask.astype(float))
    ax.pcolormesh(
        cells.x_edges,
        cells.y_edges,
        masked,
        cmap=ListedColormap([CELL_COLOUR]),
        vmin=0.0,
        vmax=1.0,
        zorder=0,
        linewidth=0,
    )
    ax.add_patch(
        Rectangle((0, 0), 0, 0, facecolor=CELL_COLOUR, edgecolor="none", label=cells.label)
    )  # the legend entry


def draw_moves(ax: Any, moves: Moves) -> None:
    ax.plot([], [], color="0.15", linewidth=0.8, label=moves.label)  # the legend entry
    arrow = {"arrowstyle": "->", "color": "0.15", "linewidth": 0.8, "shrinkA": 0, "shrinkB": 2}
    for i, (start, end) in enumerate(np.asarray(moves.moves, float)):
        ax.annotate("", xy=tuple(end), xytext=tuple(start), zorder=4, arrowprops=arrow)
        ax.annotate(str(i + 1), xy=tuple(end), xytext=(3, 3), textcoords="offset points", fontsize=7, zorder=5)


DRAW = {Shelf: draw_shelf, Squares: draw_squares, Outline: draw_outline, Cells: draw_cells, Moves: draw_moves}


def draw_scene(ax: Any, shapes: Sequence[Shape]) -> None:
    """Each of ``shapes`` into ``ax``, in order."""
    for shape in shapes:
        DRAW[type(shape)](ax, shape)  # type: ignore[operator]

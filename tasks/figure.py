"""How the report's samples figure shows a domain, as plain data: which columns of a generated
action each row plots, over which axes, in front of which scene, what the title says of the
instance and which episode it shows. A domain's spec names its layout (``DomainSpec.layout``);
a scene is a list of shapes seen from above, which ``gandi.report.scenes`` draws, so the domains
draw nothing themselves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Union

import numpy as np

Limits = tuple[tuple[float, float], tuple[float, float]]  # (x0, x1), (y0, y1)


@dataclass(frozen=True)
class FigureInstance:
    """The instance the samples figure shows: one episode of the experience cache."""

    omega: np.ndarray  # the instance parameters, as the episode stores them
    context: np.ndarray  # the episode's root context, which every generator is conditioned on
    on_contexts: np.ndarray  # the episode's on-target edges in path order: the context each action was drawn in
    on_actions: np.ndarray  # and the action, as the planner stored it (with a leading choice column if any)


@dataclass(frozen=True)
class Shelf:
    """A shelf bin open at the front (y = 0): its placement region dashed, its side and back walls filled."""

    centre_x: float
    region_half_width: float
    depth: float
    wall_margin: float  # the side walls stand this far outside the region
    thickness: float
    label: str | None = None


@dataclass(frozen=True)
class Squares:
    """Axis-aligned squares of side ``size`` at ``centres`` (k, 2), one legend entry for all."""

    centres: np.ndarray
    size: float
    kind: str  # obstacle | target: how they are coloured
    label: str | None = None


@dataclass(frozen=True)
class Outline:
    """A dotted rectangle from ``low`` to ``high`` (x, y)."""

    low: tuple[float, float]
    high: tuple[float, float]
    label: str | None = None


@dataclass(frozen=True)
class Cells:
    """Grey cells of a grid (edges in x and y) where ``mask`` (ny, nx) is True."""

    x_edges: np.ndarray
    y_edges: np.ndarray
    mask: np.ndarray
    label: str | None = None


@dataclass(frozen=True)
class Moves:
    """From-to (x, y) pairs (n, 2, 2) drawn as arrows numbered in order."""

    moves: np.ndarray
    label: str | None = None


Shape = Union[Shelf, Squares, Outline, Cells, Moves]  # noqa: UP007 (a runtime alias on Python 3.10)


@dataclass(frozen=True)
class SampleView:
    """One row of the figure: two columns of the generated action over a drawing of the scene."""

    title: str
    columns: tuple[int, int]  # into the generator's action
    labels: tuple[str, str]
    limits: Limits | None = None  # None: the checkpoint's action box
    scene: Callable[[FigureInstance], Sequence[Shape]] | None = None  # the shapes behind the samples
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

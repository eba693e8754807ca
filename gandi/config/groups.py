"""The settings of the ``eval`` and ``collect`` groups, which no lower layer owns (the other
groups' settings live with the code that reads them: ``gandi.learn``, ``gandi.plan.search``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, cast

from gandi.core.declare import SAMPLER_FINGERPRINTS, Added, Range, Role, above, at_least, declared
from gandi.core.errors import ConfigError

# instance ranges: selection from 2,000,000 (eval.select_seed_start), development looks on the
# held-out range from 5,000,000, and claims settled once on the final range (docs/usage.md)
FINAL_RANGE_START = 8_000_000


@dataclass(frozen=True)
class EvalSettings:
    """Selection and final evaluation by planning, and the toy's metrics (the ``eval`` group)."""

    repetitions: int = declared(100, range=at_least(1))
    # searches of each held-out instance, each its own planner stream (null: 1)
    planner_seeds: int | None = declared(None, added=Added(since="2026-12-20"), range=at_least(1))
    seed_start: int = declared(1_000_000, range=at_least(0))
    select_every: int | None = declared(10, range=at_least(1))
    select_trials: int = declared(10, range=at_least(1))
    select_seed_start: int = declared(2_000_000, range=at_least(0))
    # how the evaluated epoch is chosen: trials, the paper's selection searches; nll, the lowest
    # held-out negative log-likelihood of a model that logs one (model.family=flow), no searches
    select_by: str = declared("trials", added=Added("2026-12-24", "trials", SAMPLER_FINGERPRINTS))
    time_limit: float | None = declared(None, range=above(0))
    sampler_buffer: int = declared(256, range=at_least(1))
    sampler_lookahead: int = declared(0, range=at_least(0))
    workers: int = declared(1, role=Role.BOOKKEEPING, range=at_least(1))
    compare_uniform: bool = True
    # share of a learned sampler's actions drawn uniformly (0: the paper's)
    uniform_mix: float = declared(0.0, range=Range(0.0, high=1.0))
    progress_every_seconds: float = declared(5.0, role=Role.BOOKKEEPING, range=at_least(0))
    n_samples: int = declared(2000, range=at_least(1))  # the toy
    mmd_bandwidth: float = declared(0.2, range=above(0))
    ratio_points: int = declared(5000, range=at_least(1))

    # the keys the toy's evaluation reads; planning reads the others
    TOY_KEYS: ClassVar[frozenset[str]] = frozenset({"n_samples", "mmd_bandwidth", "ratio_points"})
    SELECT_BY: ClassVar[tuple[str, ...]] = ("trials", "nll")

    def __post_init__(self) -> None:
        if self.select_by not in self.SELECT_BY:
            raise ConfigError(f"eval.select_by: must be one of {list(self.SELECT_BY)} (got {self.select_by!r})")

    @property
    def searches_per_instance(self) -> int:
        return 1 if self.planner_seeds is None else self.planner_seeds

    def eval_seeds(self) -> list[int]:
        return list(range(self.seed_start, self.seed_start + self.repetitions))

    def selection_seeds(self) -> list[int]:
        return list(range(self.select_seed_start, self.select_seed_start + self.select_trials))


def first_episode_seed(seed_start: int, run_seed: int, seed_stride: int | None, shared: bool) -> int:
    """The first instance seed of ``run_seed``'s episodes: ``seed_start`` when every seed shares
    them (``seed_stride`` unused), else its own range's start."""
    return seed_start if shared else seed_start + run_seed * int(cast(int, seed_stride))


@dataclass(frozen=True)
class CollectSettings:
    """Search experience with the uniform sampler (the ``collect`` group; each key declares its role)."""

    cache_dir: str = declared("outputs/cache", role=Role.SCHEDULE)
    seed_start: int = declared(0, role=Role.EVALUATION, range=at_least(0))
    # training seed s collects from seed_start + s * seed_stride, at most this many
    seed_stride: int = declared(10_000, role=Role.EPISODES, range=at_least(1))
    # true: every training seed learns from the same episodes (every run's, before the key)
    shared_across_seeds: bool = declared(False, role=Role.EPISODES, added=Added(since="2026-12-20", absent=True))
    max_searches: int = declared(10000, role=Role.EVALUATION, range=at_least(1))
    cache_instances: bool = declared(True, role=Role.EVALUATION)
    progress_every_seconds: float = declared(5.0, role=Role.BOOKKEEPING, range=at_least(0))

    def first_seed(self, run_seed: int) -> int:
        """The first instance seed the training seed ``run_seed`` collects its episodes from."""
        return first_episode_seed(self.seed_start, run_seed, self.seed_stride, self.shared_across_seeds)

    def seed_end(self, run_seed: int) -> int | None:
        """The end of ``run_seed``'s collection range (None: unbounded, the shared convention)."""
        return None if self.shared_across_seeds else self.first_seed(run_seed) + self.seed_stride

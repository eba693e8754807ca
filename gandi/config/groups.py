"""The settings of the ``eval``, ``collect`` and ``diagnose`` groups, which no lower layer owns (the other
groups' settings live with the code that reads them: ``gandi.learn``, ``gandi.plan.search``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from gandi.config.seed_ranges import HELD_OUT_RANGE_START, SELECTION_RANGE_START, collection_end, first_episode_seed
from gandi.core.declare import SAMPLER_FINGERPRINTS, Added, Range, Role, above, at_least, check, declared, metadata
from gandi.core.errors import ConfigError


@dataclass(frozen=True)
class EvalSettings:
    """Selection and final evaluation by planning, and the toy's metrics (the ``eval`` group)."""

    repetitions: int = declared(100, range=at_least(1))
    # searches of each held-out instance, each its own planner stream (null: 1)
    planner_seeds: int | None = declared(None, added=Added(since="2026-12-20"), range=at_least(1))
    seed_start: int = declared(HELD_OUT_RANGE_START, range=at_least(0))
    select_every: int | None = declared(10, range=at_least(1))
    select_trials: int = declared(10, range=at_least(1))
    select_seed_start: int = declared(SELECTION_RANGE_START, range=at_least(0))
    # how the evaluated epoch is chosen: trials, the paper's selection searches; nll, the lowest
    # held-out negative log-likelihood of a model that logs one (model.family=flow), no searches
    select_by: str = declared(
        "trials", added=Added("2026-12-24", "trials", SAMPLER_FINGERPRINTS), choices=("trials", "nll")
    )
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

    def __post_init__(self) -> None:
        check(self, "eval")

    @property
    def searches_per_instance(self) -> int:
        return 1 if self.planner_seeds is None else self.planner_seeds

    def eval_seeds(self) -> list[int]:
        return list(range(self.seed_start, self.seed_start + self.repetitions))

    def selection_seeds(self) -> list[int]:
        return list(range(self.select_seed_start, self.select_seed_start + self.select_trials))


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

    def __post_init__(self) -> None:
        check(self, "collect")

    def first_seed(self, run_seed: int) -> int:
        """The first instance seed the training seed ``run_seed`` collects its episodes from."""
        return first_episode_seed(self.seed_start, run_seed, self.seed_stride, self.shared_across_seeds)

    def seed_end(self, run_seed: int) -> int | None:
        """The end of ``run_seed``'s collection range (None: unbounded, the shared convention)."""
        return collection_end(self.seed_start, run_seed, self.seed_stride, self.shared_across_seeds)


BUDGET_FACTORS = (0.25, 0.5, 1, 2, 4)  # diagnose.budgets=null: these multiples of the planner's count budget


@dataclass(frozen=True)
class DiagnoseSettings:
    """What ``python -m gandi.diagnose`` measures (the ``diagnose`` group; conf/config.yaml
    documents each key)."""

    seed_start: int = field(metadata=metadata(range=at_least(0)))
    instances: int = declared(20, range=at_least(1))
    # count budgets for uniform_success_by_budget besides the planner's; null: BUDGET_FACTORS times it
    budgets: tuple[int, ...] | None = declared(None, range=at_least(1))
    draws_per_state: int = declared(30, range=at_least(1))  # actions each sampler draws at a rollout state
    classify_per_state: int = declared(8, range=at_least(1))  # of their feasible ones, those judged live or dead
    max_depth: int = declared(10, range=at_least(1))  # rollout states deeper than this are not measured
    solver_samples: int = declared(1000, range=at_least(1))
    checkpoint: str | None = None

    def __post_init__(self) -> None:
        check(self, "diagnose")

    def measured_budgets(self, configured: int) -> tuple[int, ...]:
        """The count budgets measured, the planner's ``configured`` one among them."""
        given = self.budgets if self.budgets is not None else [max(1, round(configured * f)) for f in BUDGET_FACTORS]
        return tuple(sorted(set(given) | {configured}))

    @classmethod
    def from_group(cls, d: Mapping[str, Any]) -> DiagnoseSettings:
        """From the plain ``diagnose`` group (its ranges checked with the config's, ``gandi.config.inputs``)."""
        checkpoint = None if d["checkpoint"] is None else str(d["checkpoint"])
        if checkpoint is not None and not Path(checkpoint).is_file():
            raise ConfigError(f"diagnose.checkpoint: no such file (got {checkpoint!r})")
        budgets = None if d["budgets"] is None else tuple(int(b) for b in d["budgets"])
        return cls(
            int(d["seed_start"]),
            int(d["instances"]),
            budgets,
            int(d["draws_per_state"]),
            int(d["classify_per_state"]),
            int(d["max_depth"]),
            int(d["solver_samples"]),
            checkpoint,
        )

"""Search experience: run the planner with the uniform sampler on seeded instances, label every
(context, action) edge of each successful search tree on-target (on the solution path) or
off-target (in the tree, not on the path), and keep the episodes in an on-disk cache. An
episode also keeps every action its search drew (``Draws``), the infeasible ones included,
with its outcome, its own arm checks and those of its expansion; episode files written before
``EPISODE_FORMAT`` 2 have none.

The cache lives under a key derived from everything that produced it (the domain and planner
settings, the first seed, the sampler), so runs share it; asking for more episodes extends it
from the next unused seed. Every file is written atomically and listed in the manifest with
its sha256, so a half-written or corrupted file is detected and named.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.errors import CheckpointError
from gandi.core.io import atomic_write, atomic_write_json
from gandi.core.progress import Progress
from gandi.plan.data import LabelledActions, LabelledDraws
from gandi.plan.search import FEASIBLE, DrawLog, SearchResult

log = logging.getLogger(__name__)

FORMAT = "gandi.experience/1"  # the manifest's
# an episode file's: 2 adds the draws, 3 a staged sampler's inner tries, 4 each draw's own arm
# checks (files without a format are 1)
EPISODE_FORMAT = 4


class ExperienceError(CheckpointError):
    """An experience file is missing, corrupt or from another cache; the message names it."""


@dataclass
class Draws:
    """Every action one search drew: ``actions[i]`` was drawn at expansion ``expansion[i]``, for
    the context ``contexts[expansion[i]]``; its outcome is ``reasons[outcome[i]]`` (reasons[0]
    is feasible, ""); ``checks[e]`` are the arm checks expansion e cost, its sampler's included,
    and ``action_checks[i]`` those of draw i's own feasibility check (the rest of an expansion's
    are its sampler's: stow's base search)."""

    contexts: np.ndarray  # (expansions, *context_shape)
    expansion: np.ndarray  # (draws,) int
    actions: np.ndarray  # (draws, action_dim)
    outcome: np.ndarray  # (draws,) int, an index into reasons
    reasons: list[str]
    checks: np.ndarray  # (expansions,) int
    action_checks: np.ndarray | None = None  # (draws,) int; None: an episode file of format 3 or older

    @classmethod
    def from_log(cls, log: DrawLog, like_context: Any, like_action: Any) -> Draws:
        reasons = [FEASIBLE, *sorted({o for outcomes in log.outcomes for o in outcomes} - {FEASIBLE})]
        index = {r: i for i, r in enumerate(reasons)}
        sizes = [len(a) for a in log.actions]
        return cls(
            np.stack(log.contexts) if log.contexts else np.zeros((0, *np.shape(like_context))),
            np.repeat(np.arange(len(sizes)), sizes),
            np.concatenate(log.actions) if log.actions else np.zeros((0, *np.shape(like_action))),
            np.array([index[o] for outcomes in log.outcomes for o in outcomes], dtype=np.int64),
            reasons,
            np.asarray(log.checks, dtype=np.int64),
            np.array([c for per_expansion in log.action_checks for c in per_expansion], dtype=np.int64),
        )

    @property
    def feasible(self) -> np.ndarray:
        return self.outcome == 0

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class Episode:
    seed: int
    omega: np.ndarray
    s0: np.ndarray
    on_contexts: np.ndarray
    on_actions: np.ndarray
    off_contexts: np.ndarray
    off_actions: np.ndarray
    draws: Draws | None = None  # None: an episode file from before the draws were kept
    # stow's bases tried, (n, 5) rows (placement x, y, base x, y, reached); None: not recorded
    base_tries: np.ndarray | None = None

    @classmethod
    def from_search(
        cls, seed: int, omega: np.ndarray, s0: Any, result: SearchResult, base_tries: np.ndarray | None = None
    ) -> Episode:
        """Label the tree's edges: on-target on the root-goal path, off-target elsewhere; with the
        search's draws where it recorded them, and its sampler's base tries where given."""
        on_path = set(result.path)
        edges = result.nodes[1:]
        on = [n for n in edges if n.id in on_path]
        off = [n for n in edges if n.id not in on_path]

        def stack(ns: list, attr: str, like: Any) -> np.ndarray:
            return np.stack([getattr(n, attr) for n in ns]) if ns else np.zeros((0, *np.shape(like)))

        like_c, like_a = edges[0].context if edges else np.zeros(0), edges[0].action if edges else np.zeros(0)
        return cls(
            seed,
            np.asarray(omega, float),
            np.asarray(s0, float),
            stack(on, "context", like_c),
            stack(on, "action", like_a),
            stack(off, "context", like_c),
            stack(off, "action", like_a),
            None if result.draws is None else Draws.from_log(result.draws, like_c, like_a),
            base_tries,
        )

    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        draws = {}
        if self.draws is not None:
            d = self.draws
            draws = {
                "format": np.int64(EPISODE_FORMAT),
                "draw_contexts": d.contexts,
                "draw_expansion": d.expansion,
                "draw_actions": d.actions,
                "draw_outcome": d.outcome,
                "draw_reasons": np.array(d.reasons, dtype=str),
                "draw_checks": d.checks,
            }
            if d.action_checks is not None:
                draws["draw_action_checks"] = d.action_checks
        if self.base_tries is not None:
            draws["base_tries"] = self.base_tries
        np.savez(
            buf,
            seed=np.int64(self.seed),
            omega=self.omega,
            s0=self.s0,
            on_contexts=self.on_contexts,
            on_actions=self.on_actions,
            off_contexts=self.off_contexts,
            off_actions=self.off_actions,
            **draws,
        )
        return buf.getvalue()

    @classmethod
    def from_file(cls, path: Path) -> Episode:
        try:
            with np.load(path) as z:
                draws = None
                if "draw_actions" in z.files:
                    draws = Draws(
                        z["draw_contexts"],
                        z["draw_expansion"],
                        z["draw_actions"],
                        z["draw_outcome"],
                        [str(r) for r in z["draw_reasons"]],
                        z["draw_checks"],
                        z["draw_action_checks"] if "draw_action_checks" in z.files else None,
                    )
                return cls(
                    int(z["seed"]),
                    z["omega"],
                    z["s0"],
                    z["on_contexts"],
                    z["on_actions"],
                    z["off_contexts"],
                    z["off_actions"],
                    draws,
                    z["base_tries"] if "base_tries" in z.files else None,
                )
        except Exception as e:  # numpy raises several types for a bad zip
            raise ExperienceError(f"{path}: not a readable episode file: {e}") from e


def cache_key(fields: dict[str, Any]) -> str:
    """A short stable hash of the settings that produced a data set."""
    return hashlib.sha256(json.dumps(fields, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class ExperienceCache:
    """The episodes of one key: ``manifest.json`` plus one ``episode_<seed>.npz`` per success."""

    def __init__(self, root: Path, fields: dict[str, Any]):
        self.fields = fields
        self.key = cache_key(fields)
        self.dir = Path(root) / self.key
        self.manifest_path = self.dir / "manifest.json"
        self.manifest = self._load_manifest()

    @classmethod
    def open(cls, directory: str | Path) -> ExperienceCache:
        """An existing cache folder, by its path alone (its manifest records the key's fields)."""
        manifest_path = Path(directory) / "manifest.json"
        try:
            fields = json.loads(manifest_path.read_text())["fields"]
        except FileNotFoundError as e:
            raise ExperienceError(f"{manifest_path}: no such file (not an experience cache)") from e
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as e:
            raise ExperienceError(f"{manifest_path}: not an experience manifest: {e}") from e
        cache = cls(Path(directory).parent, fields)
        if cache.dir.resolve() != Path(directory).resolve():
            raise ExperienceError(f"{manifest_path}: its fields give key {cache.key}, not the folder's name")
        return cache

    def _load_manifest(self) -> dict[str, Any]:
        if not self.manifest_path.exists():
            return {
                "format": FORMAT,
                "key": self.key,
                "fields": self.fields,
                "next_seed": int(self.fields["seed_start"]),
                "episodes": [],
                "failed_seeds": [],
            }
        try:
            m = json.loads(self.manifest_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ExperienceError(f"{self.manifest_path}: corrupt manifest: {e}") from e
        if m.get("format") != FORMAT or m.get("key") != self.key:
            raise ExperienceError(f"{self.manifest_path}: not the manifest of experience key {self.key}")
        return m

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold an exclusive lock on this cache (other processes wait), with the manifest
        re-read inside, since another process may have extended it meanwhile."""
        self.dir.mkdir(parents=True, exist_ok=True)
        with open(self.dir / ".lock", "w") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                self.manifest = self._load_manifest()
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    @property
    def n_success(self) -> int:
        return len(self.manifest["episodes"])

    def add(self, episode: Episode | None, seed: int) -> None:
        """Record one search: a successful episode (saved) or a failure (counted)."""
        if episode is None:
            self.manifest["failed_seeds"].append(seed)
        else:
            name = f"episode_{seed:07d}.npz"
            data = episode.to_bytes()
            atomic_write(self.dir / name, lambda f: f.write(data))
            self.manifest["episodes"].append(
                {
                    "seed": seed,
                    "file": name,
                    "sha256": hashlib.sha256(data).hexdigest(),
                    "n_on": len(episode.on_actions),
                    "n_off": len(episode.off_actions),
                    "n_draws": None if episode.draws is None else len(episode.draws),
                    "n_base_tries": None if episode.base_tries is None else len(episode.base_tries),
                }
            )
        self.manifest["next_seed"] = seed + 1
        atomic_write_json(self.manifest_path, self.manifest)

    def load(self, n: int) -> list[Episode]:
        """The first n successful episodes, checked against their recorded hashes."""
        out = []
        for entry in self.manifest["episodes"][:n]:
            path = self.dir / entry["file"]
            if not path.is_file():
                raise ExperienceError(f"{path}: listed in {self.manifest_path} but missing")
            if _sha256(path) != entry["sha256"]:
                raise ExperienceError(f"{path}: contents do not match the manifest (corrupted or half-written)")
            out.append(Episode.from_file(path))
        return out


def collect(
    cache: ExperienceCache,
    n_success: int,
    run_episode: Callable[[int], Episode | None],
    max_searches: int | None = None,
    progress_every_seconds: float = 5.0,
    seed_end: int | None = None,
) -> list[Episode]:
    """Extend ``cache`` until it holds ``n_success`` successful episodes; return the first n.

    ``run_episode(seed)`` plans one instance and returns its labelled episode, or None on failure.
    The instance seeds stay below ``seed_end`` (a training seed's own range), if given.
    """
    if n_success < 1:  # train.episodes' declared range keeps a config's out of here
        raise ValueError(f"collecting needs at least one episode (got {n_success})")
    progress = Progress("collect", n_success, "episodes", log, progress_every_seconds, initial=cache.n_success)
    searches = 0
    while cache.n_success < n_success:
        if max_searches is not None and searches >= max_searches:
            raise RuntimeError(
                f"collect: only {cache.n_success} successes after {searches} searches "
                f"(collect.max_searches={max_searches}); raise the planner budget or the limit"
            )
        seed = int(cache.manifest["next_seed"])
        if seed_end is not None and seed >= seed_end:
            raise RuntimeError(
                f"collect: only {cache.n_success} successes in this training seed's instance range "
                f"[{cache.fields['seed_start']}, {seed_end}) (collect.seed_stride); raise collect.seed_stride "
                "or the planner budget"
            )
        before = cache.n_success
        cache.add(run_episode(seed), seed)
        searches += 1
        tried = cache.n_success + len(cache.manifest["failed_seeds"])
        progress.update(
            cache.n_success - before, f"{tried} searches ({100.0 * cache.n_success / max(tried, 1):.0f}% solved)"
        )
    progress.close()
    return cache.load(n_success)


def n_draws(episodes: list[Episode]) -> int | None:
    """How many actions the episodes' searches drew, or None when some episode predates the draws."""
    if any(e.draws is None for e in episodes):
        return None
    return sum(len(e.draws) for e in episodes if e.draws is not None)


Columns = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (contexts, actions) -> what is learned of the actions


def labelled_actions(episodes: list[Episode], columns: Columns = lambda c, a: a) -> LabelledActions:
    """Pool the episodes' on- and off-target pairs; ``columns`` maps the actions, at their
    contexts, to what is learned of them (``gandi.plan.views.ActionView.rows``)."""

    def cat(attr: str) -> np.ndarray:
        return np.concatenate([getattr(e, attr) for e in episodes])

    def omegas(attr: str) -> np.ndarray:  # each pair's episode omega
        return np.concatenate(
            [np.repeat(np.asarray(e.omega, float)[None], len(getattr(e, attr)), axis=0) for e in episodes]
        )

    return LabelledActions(
        columns(cat("on_contexts"), cat("on_actions")),
        cat("on_contexts"),
        columns(cat("off_contexts"), cat("off_actions")),
        cat("off_contexts"),
        omegas("on_actions"),
        omegas("off_actions"),
    )


def labelled_draws(episodes: list[Episode], columns: Columns = lambda c, a: a) -> LabelledDraws | None:
    """Every draw of the episodes' searches, each with its context and feasibility; None when some
    episode predates the draws. ``columns`` picks the action columns to learn, as ``labelled_actions``."""
    if any(e.draws is None for e in episodes):
        return None
    draws = [e.draws for e in episodes if e.draws is not None]
    contexts = np.concatenate([d.contexts[d.expansion] for d in draws])
    return LabelledDraws(
        columns(contexts, np.concatenate([d.actions for d in draws])),
        contexts,
        np.concatenate([d.feasible for d in draws]),
        np.concatenate([np.full(len(d), i) for i, d in enumerate(draws)]),
    )


def labelled_base_tries(episodes: list[Episode]) -> LabelledDraws | None:
    """Every base the episodes' searches tried: rows (placement x, y, base x, y) at the omega of
    their episode (stow's: the obstacles), labelled reached or not; None when some episode
    predates the base tries."""
    if any(e.base_tries is None for e in episodes):
        return None
    tries = [np.asarray(e.base_tries, float).reshape(-1, 5) for e in episodes]
    return LabelledDraws(
        np.concatenate([t[:, :4] for t in tries]),
        np.concatenate([np.repeat(np.asarray(e.omega, float)[None], len(t), axis=0) for e, t in zip(episodes, tries)]),
        np.concatenate([t[:, 4] > 0.5 for t in tries]),
        np.concatenate([np.full(len(t), i) for i, t in enumerate(tries)]),
    )

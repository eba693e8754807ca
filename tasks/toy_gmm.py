"""The paper's illustrative domain: on-target p and off-target q are known Gaussian mixtures.

p: two Gaussians at (1, 1) and (3, 1); q: three at (1, 1), (3, 1) and (2, 2) with larger
variances. Because both are known, the true ratio w = p/q and fresh samples of p are
available, so a learned ratio and a learned sampler can be measured exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gandi.core.declare import Role, at_least, metadata
from gandi_tasks.spec import MISSING, PROBLEM, DomainSpec, register


@dataclass(frozen=True)
class GaussianMixture:
    means: np.ndarray  # (K, d)
    covs: np.ndarray  # (K, d, d)
    weights: np.ndarray  # (K,), sums to 1

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], key: str) -> GaussianMixture:
        """Build from ``means``, ``weights`` and either ``covs`` (K full matrices) or ``stds``
        (K isotropic standard deviations); ``key`` names the block in the domain group, which a
        ValueError's message starts with."""
        means = np.asarray(cfg["means"], dtype=float)
        if means.ndim != 2 or len(means) == 0:
            raise ValueError(f"{key}.means: must be a non-empty list of points (got {cfg['means']})")
        k, d = means.shape
        if cfg.get("covs") is not None:
            covs = np.asarray(cfg["covs"], dtype=float)
            if covs.shape != (k, d, d):
                raise ValueError(f"{key}.covs: must have shape ({k}, {d}, {d}) (got {covs.shape})")
        else:
            stds = np.asarray(cfg["stds"], dtype=float)
            if stds.shape != (k,) or np.any(stds <= 0):
                raise ValueError(f"{key}.stds: must be {k} positive numbers (got {cfg['stds']})")
            covs = stds[:, None, None] ** 2 * np.eye(d)
        try:
            np.linalg.cholesky(covs)
        except np.linalg.LinAlgError as e:
            raise ValueError(f"{key}.covs: must be symmetric positive definite (got {covs.tolist()})") from e
        weights = np.asarray(cfg["weights"], dtype=float)
        if weights.shape != (k,) or np.any(weights < 0) or weights.sum() <= 0:
            raise ValueError(
                f"{key}.weights: must be {k} non-negative numbers with a positive sum (got {cfg['weights']})"
            )
        return cls(means, covs, weights / weights.sum())

    @property
    def dim(self) -> int:
        return self.means.shape[1]

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        comp = rng.choice(len(self.weights), size=n, p=self.weights)
        chol = np.linalg.cholesky(self.covs)
        z = rng.standard_normal((n, self.dim))
        return self.means[comp] + np.einsum("nij,nj->ni", chol[comp], z)

    def component_log_densities(self, x: np.ndarray) -> np.ndarray:
        """log(weight_k * N(x; mean_k, cov_k)), shape (n, K)."""
        x = np.atleast_2d(x)
        inv = np.linalg.inv(self.covs)
        _, logdet = np.linalg.slogdet(self.covs)
        diff = x[:, None, :] - self.means[None]
        maha = np.einsum("nki,kij,nkj->nk", diff, inv, diff)
        log_norm = -0.5 * (self.dim * np.log(2 * np.pi) + logdet)
        with np.errstate(divide="ignore"):
            return np.log(self.weights) + log_norm - 0.5 * maha

    def log_pdf(self, x: np.ndarray) -> np.ndarray:
        return np.logaddexp.reduce(self.component_log_densities(x), axis=1)


class ToyGMM:
    """p (on-target) and q (off-target) mixtures, with n_p and n_q samples per data set."""

    name = "toy_gmm"
    context_shape = (0,)  # the toy is unconditional

    def __init__(
        self,
        p: GaussianMixture,
        q: GaussianMixture,
        n_p: int,
        n_q: int,
        action_low: Sequence[float],
        action_high: Sequence[float],
    ):
        if p.dim != q.dim:
            raise ValueError(f"q: must have the dimension of domain.p ({p.dim}) (got {q.dim})")
        for key, n in (("n_p", n_p), ("n_q", n_q)):
            if not isinstance(n, int) or isinstance(n, bool) or n < 2:
                raise ValueError(f"{key}: must be an integer >= 2 (got {n!r})")
        self.p, self.q, self.n_p, self.n_q = p, q, n_p, n_q
        self.action_low = np.asarray(action_low, float)
        self.action_high = np.asarray(action_high, float)
        if self.action_low.shape != (p.dim,) or self.action_high.shape != (p.dim,):
            raise ValueError(
                f"action_low, domain.action_high: must each have {p.dim} entries "
                f"(got {list(action_low)}, {list(action_high)})"
            )
        # q's components whose mean is not a mean of p: the modes p lacks
        self.off_modes = np.array([not np.any(np.all(np.isclose(m, p.means), axis=1)) for m in q.means])

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ToyGMM:
        return cls(
            GaussianMixture.from_config(cfg["p"], "p"),
            GaussianMixture.from_config(cfg["q"], "q"),
            cfg["n_p"],
            cfg["n_q"],
            cfg["action_low"],
            cfg["action_high"],
        )

    def sample_experience(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(on-target samples from p, off-target samples from q)."""
        return self.p.sample(self.n_p, rng), self.q.sample(self.n_q, rng)

    def true_ratio(self, x: np.ndarray) -> np.ndarray:
        return np.exp(self.p.log_pdf(x) - self.q.log_pdf(x))

    def off_mode_fraction(self, x: np.ndarray) -> float:
        """Share of samples whose most responsible q component is a mode p lacks."""
        owner = self.q.component_log_densities(x).argmax(axis=1)
        return float(self.off_modes[owner].mean())


# ---------------------------------------------------------------- the spec (gandi_tasks.spec)


@dataclass
class MixtureKeys:
    means: list[list[float]] = MISSING
    stds: list[float] | None = None
    covs: list[Any] | None = None  # full covariance matrices, one per component
    weights: list[float] = MISSING


@dataclass
class ToyGMMKeys:
    """The keys of conf/domain/toy_gmm.yaml: the whole group, the toy being no planned domain."""

    name: str = field(default="toy_gmm", metadata=PROBLEM)
    n_p: int = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=at_least(2)))
    n_q: int = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=at_least(2)))
    p: MixtureKeys = field(default=MISSING, metadata=PROBLEM)
    q: MixtureKeys = field(default=MISSING, metadata=PROBLEM)
    action_low: list[float] = field(default=MISSING, metadata=PROBLEM)
    action_high: list[float] = field(default=MISSING, metadata=PROBLEM)
    context_shape: list[int] = field(default=MISSING, metadata=PROBLEM)


SPEC = register(DomainSpec("toy_gmm", ToyGMM.from_config, presets={"toy_gmm": ToyGMMKeys}, planned=False))

"""The disk cache of instances: what it stores rebuilds the same instance, and a bad file is remade."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gandi.plan.instances import InstanceStore
from gandi_tasks.base import DomainBase


@dataclass(frozen=True)
class Drawn:
    seed: int
    values: tuple[float, ...]


class CostlyDomain(DomainBase):
    """Instances drawn from the seed; counts how often one is really made."""

    def __init__(self) -> None:
        self.made = 0

    def instance(self, seed: int) -> Drawn:
        self.made += 1
        return Drawn(seed, tuple(np.random.default_rng(seed).uniform(size=3)))

    def omega(self, instance: Drawn) -> np.ndarray:
        return np.array(instance.values)

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> Drawn:
        return Drawn(seed, tuple(float(v) for v in omega))


class UncachedDomain(CostlyDomain):
    instance_from_omega = DomainBase.instance_from_omega  # back to the default: nothing to cache


def test_a_cached_instance_is_made_once_and_rebuilt_exactly(tmp_path):
    domain = CostlyDomain()
    first = InstanceStore(domain, tmp_path).get(5)
    again = InstanceStore(domain, tmp_path).get(5)
    assert again == first == domain.instance(5)
    assert domain.made == 2  # the first get and the direct call above; the second get read the file
    assert (tmp_path / "5.npy").is_file()


def test_an_unreadable_file_is_remade(tmp_path):
    domain = CostlyDomain()
    (tmp_path / "5.npy").write_bytes(b"not a numpy file")
    assert InstanceStore(domain, tmp_path).get(5) == Drawn(5, tuple(np.random.default_rng(5).uniform(size=3)))
    assert np.load(tmp_path / "5.npy").shape == (3,)


def test_without_a_directory_or_the_inverse_nothing_is_written(tmp_path):
    assert InstanceStore(CostlyDomain(), None).get(1).seed == 1
    assert InstanceStore(UncachedDomain(), tmp_path).get(1).seed == 1
    assert list(tmp_path.iterdir()) == []

"""The models by name, torch-free: what the config check, the settings and the report's front
read of each sampler (its colour, whether it trains, its options, its families).

Each name, colour and flag is written here once. ``gandi.learn.registry`` gives every entry its
torch-backed parts (what it trains on, how it is fit, loaded and planned with) and keeps this
table in step with its own (an entry registered there at run time is here too), so that a
command refuses bad input before torch loads.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from gandi.core.errors import ConfigError
from gandi.learn.options import FAMILIES, CVAESettings, FamilySettings, SIRSettings

DEFAULT_FAMILY = FAMILIES[0]  # gan: a model's entry as it is
GENERATOR_FAMILIES = FAMILIES[1:]  # replay, flow: the other generators of a GAN's targets
GENERATOR_OPTIONS = FamilySettings.from_options

# parses the model group's own keys into the model's settings (``LearnSettings.options``)
Options = Callable[[Mapping[str, Any]], Any]


@dataclass(frozen=True)
class Model:
    """One sampler as the torch-free code sees it."""

    name: str
    colour: str  # in the report's curves
    trained: bool = True  # False: nothing trained (the uniform sampler), so no episodes in the report
    in_sample_figure: bool = False  # drawn in the report's samples.png
    options: Options | None = None  # raises ConfigError on a bad key; None: the model has none
    families: tuple[str, ...] = ()  # model.family's choices besides DEFAULT_FAMILY
    # it plans with a staged base search, which a learned domain.base_proposal orders (sir's)
    stages_bases: bool = False

    def check_family(self, family: str) -> None:
        """A ConfigError unless ``family`` is one of the model's."""
        if family != DEFAULT_FAMILY and family not in self.families:
            known = [DEFAULT_FAMILY, *self.families]
            raise ConfigError(f"model.family: model={self.name} has the families {known} (got {family!r})")

    def parse_options(self, values: Mapping[str, Any]) -> Any:
        """The model group's own keys as the model's settings, its family checked; None for a
        model without options."""
        if self.options is None:
            return None
        parsed = self.options(values)
        self.check_family(getattr(parsed, "family", DEFAULT_FAMILY))
        return parsed


MODELS: dict[str, Model] = {
    model.name: model
    for model in (
        Model("uniform", "0.4", trained=False),
        Model("gan", "tab:blue", in_sample_figure=True, options=GENERATOR_OPTIONS, families=GENERATOR_FAMILIES),
        Model("gan_unweighted", "tab:orange", options=GENERATOR_OPTIONS, families=GENERATOR_FAMILIES),
        Model("gan_weighted", "tab:brown", options=GENERATOR_OPTIONS),
        Model("gandi", "tab:red", in_sample_figure=True, options=GENERATOR_OPTIONS, families=GENERATOR_FAMILIES),
        Model("cvae", "tab:purple", options=CVAESettings.from_options),
        Model("sir", "tab:green", options=SIRSettings.from_options, stages_bases=True),
    )
}


def model_of(name: str) -> Model:
    """The entry of ``model.name``; a ConfigError naming the key for a name the table lacks."""
    if name not in MODELS:
        raise ConfigError(f"model.name: must be one of {list(MODELS)} (got {name!r})")
    return MODELS[name]

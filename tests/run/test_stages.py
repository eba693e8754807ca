"""Which stages a run goes through: decided once, by ``stages_of``, from the ``stage`` setting,
the model's registry entry and the domain's experiment."""

from __future__ import annotations

import pytest

from gandi.config.settings import RunSettings
from gandi.run.job import stages_of
from gandi.run.planning import PlanningExperiment
from gandi.run.toy import ToyExperiment

EVERY = {"collect", "targets", "train", "selection", "evaluation"}


@pytest.mark.parametrize(
    "overrides, stages",
    [
        (("model=gandi",), EVERY),
        (("model=sir",), EVERY),  # its one checkpoint is its selection (PlanningExperiment.selection)
        (("model=uniform",), {"evaluation"}),  # the domain's own sampler: nothing to learn
        (("model=uniform", "stage=collect"), {"collect"}),  # fills the experience cache all the same
        (("model=gan", "stage=collect"), {"collect"}),
        (("model=gan", "stage=train"), {"collect", "targets", "train"}),
        (("model=uniform", "stage=train"), set()),
        (("domain=toy_gmm", "model=gandi"), EVERY - {"selection"}),  # the toy has no epochs to choose among
        (("domain=toy_gmm", "model=uniform"), EVERY - {"selection"}),  # its uniform sampler spans its data's box
    ],
)
def test_the_stages_of_a_run(compose_cfg, overrides, stages):
    settings = RunSettings.from_config(compose_cfg(*overrides))
    experiment = ToyExperiment if settings.domain["name"] == "toy_gmm" else PlanningExperiment
    assert stages_of(settings, experiment) == stages  # type: ignore[arg-type]  # its class attributes

"""``model.family=flow`` in a run: fit on all but a held-out share of the targets (whole contexts
held out), its held-out likelihood logged every epoch to TensorBoard and results.json, and
``eval.select_by=nll`` choosing the epoch with no searches."""

from __future__ import annotations

import json

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from gandi.core.errors import ConfigError
from gandi.learn.options import FamilySettings
from gandi.learn.registry import model_spec
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.learn.training.module_fit import HELD_OUT_NLL, held_out_split


def test_whole_contexts_are_held_out_until_they_hold_the_share():
    contexts = torch.repeat_interleave(torch.arange(20.0), 5)[:, None]  # 20 contexts of 5 rows
    rows = (torch.randn(100, 2), contexts, torch.rand(100))
    train, held = held_out_split(rows, 0.2, seed=3)
    assert len(train[0]) + len(held[0]) == 100 and 20 <= len(held[0]) <= 25
    assert not set(held[1].flatten().tolist()) & set(train[1].flatten().tolist())
    assert held_out_split(rows, 0.2, seed=3)[1][1].tolist() == held[1].tolist()  # the seed decides
    one_context = (torch.randn(50, 2), torch.zeros(50, 1))
    train, held = held_out_split(one_context, 0.2, seed=0)
    assert len(held[0]) == 10 and len(train[0]) == 40  # rows, when there is one context only


def test_the_flow_family_learns_gandis_weighted_pool_and_selects_by_likelihood():
    gandi, gan = model_spec("gandi", FamilySettings(family="flow")), model_spec("gan", FamilySettings(family="flow"))
    assert gandi.held_out_likelihood and gan.held_out_likelihood and gandi.selects_epoch
    assert gandi.targets.__name__ == "weighted_pool" and gan.targets is model_spec("gan").targets
    assert (
        not model_spec("gandi").held_out_likelihood
        and not model_spec("gandi", FamilySettings(family="replay")).held_out_likelihood
    )


def _flow_run(compose_cfg, tmp_path, *extra: str):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing",
        "train.episodes=3",
        "train.max_epochs=6",
        "eval.select_every=2",
        "train.histograms=false",
        "eval.repetitions=4",
        "planner.budget.max_samples=300",
        f"collect.cache_dir={tmp_path / 'cache'}",
        *extra,
    )
    run(cfg, tmp_path / "run")
    return json.loads((tmp_path / "run" / "results.json").read_text())


def test_a_flow_run_logs_its_held_out_likelihood_and_chooses_its_epoch_by_it(compose_cfg, tmp_path):
    r = _flow_run(compose_cfg, tmp_path, "model=gandi", "model.family=flow", "eval.select_by=nll")
    nll = r["training"]["heldout_nll"]
    assert r["family"] == "flow" and len(nll) == r["training"]["epochs"] == 6 and r["training"]["n_heldout"] > 0
    assert "selection" not in r and set(r["selection_nll"]) == {"2", "4", "6"}  # no selection searches
    saved = {e: nll[int(e) - 1] for e in r["selection_nll"]}
    assert r["selection_nll"] == pytest.approx(saved, abs=1e-4)
    assert r["chosen_epoch"] == int(min(saved, key=lambda e: (saved[e], int(e))))
    ckpt = load_checkpoint(tmp_path / "run" / "checkpoints" / f"epoch_{r['chosen_epoch']:03d}.pt", GENERATOR_FORMAT)
    assert "flow_spec" in ckpt and ckpt["metrics"][HELD_OUT_NLL] == pytest.approx(
        saved[str(r["chosen_epoch"])], abs=1e-4
    )
    events = EventAccumulator(str(tmp_path / "run" / "tb"))
    events.Reload()
    logged = [e.value for e in events.Scalars(HELD_OUT_NLL)]
    assert logged == pytest.approx(nll, abs=1e-4)


def test_selection_by_likelihood_is_refused_for_a_model_that_logs_none(compose_cfg, tmp_path):
    with pytest.raises(ConfigError, match="eval.select_by: nll chooses by a held-out likelihood, and model=gan"):
        _flow_run(compose_cfg, tmp_path, "model=gan", "eval.select_by=nll")
    assert not (tmp_path / "cache").exists()


def test_selection_by_likelihood_never_chooses_a_diverged_epoch(tmp_path):
    from gandi.core.errors import CheckpointError
    from gandi.learn.training.callbacks import epoch_checkpoint_name
    from gandi.learn.training.checkpoint import save_checkpoint
    from gandi.run.planning import select_by_likelihood

    def saved(epoch: int, nll: float) -> None:
        payload = {"epoch": epoch, "metrics": {HELD_OUT_NLL: nll}}
        save_checkpoint(tmp_path / epoch_checkpoint_name(epoch), payload, GENERATOR_FORMAT)

    saved(2, 1.0)
    saved(4, float("nan"))  # a fit that diverged: its last checkpoint holds non-finite weights too
    assert select_by_likelihood(tmp_path)[0] == 2
    saved(6, 0.5)
    assert select_by_likelihood(tmp_path)[0] == 6
    for epoch in (2, 6):
        (tmp_path / epoch_checkpoint_name(epoch)).unlink()
    with pytest.raises(CheckpointError, match="no epoch has a finite val/heldout_nll"):
        select_by_likelihood(tmp_path)

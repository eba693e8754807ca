"""The planning experiment's stages in this process (``gandi.run.job.run``): a run that only
collects, one that stops after training, and what an evaluation with a uniform mix records.
The command line's runs are tests/cli/test_planning_cli.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gandi.run.job import run


def test_collect_stage_only_collects(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing", "stage=collect", "train.episodes=2", f"collect.cache_dir={tmp_path / 'cache'}"
    )
    r = run(cfg, tmp_path / "run")
    assert r["experience"]["episodes"] == 2 and "success_rate" not in r
    manifest = json.loads((Path(r["experience"]["cache"]) / "manifest.json").read_text())
    edges = sum(e["n_on"] + e["n_off"] for e in manifest["episodes"])
    assert r["experience"]["n_draws"] == sum(e["n_draws"] for e in manifest["episodes"]) > edges  # and the dropped
    assert not (tmp_path / "run" / "checkpoints").exists()
    assert len(list((tmp_path / "cache").glob("bin_packing/*/episode_*.npz"))) == 2
    from gandi.plan.experience import Episode

    draws = Episode.from_file(Path(r["experience"]["cache"]) / manifest["episodes"][0]["file"]).draws
    assert draws is not None and draws.action_checks is not None  # each draw's own arm checks, read back
    assert draws.action_checks[draws.feasible].min() >= 1  # a feasible placement passed the arm check
    by_expansion = np.bincount(draws.expansion, weights=draws.action_checks, minlength=len(draws.checks))
    assert np.all(by_expansion <= draws.checks) and draws.action_checks.sum() > 0


def test_train_stage_trains_without_selection_or_evaluation(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing",
        "model=gan",
        "stage=train",
        "train.episodes=2",
        "train.max_epochs=3",
        "train.histograms=false",
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    r = run(cfg, tmp_path / "run")
    assert r["training"]["epochs"] == 3 and "success_rate" not in r and "chosen_epoch" not in r
    assert (tmp_path / "run" / "checkpoints" / "epoch_003.pt").is_file()
    assert len(r["training"]["spread_share"]) == 2 and all(v > 0 for v in r["training"]["spread_share"])


def test_uniform_mix_runs_and_is_recorded_with_the_coverage(tmp_path, compose_cfg):
    # in this process: the command line is the tests' above, this one is about what a mixed sampler records
    args = [
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=bin_packing",
        "model=gandi",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=4",
        "eval.select_trials=2",
        "train.histograms=false",
        "planner.budget.max_samples=300",
        "eval.compare_uniform=false",
    ]
    run(compose_cfg(*args, "eval.uniform_mix=0.5"), tmp_path / "mixed")
    r = json.loads((tmp_path / "mixed" / "results.json").read_text())
    assert r["uniform_mix"] == 0.5 and 0 < r["feasible_share"] <= 1
    assert r["feasible_share_by_depth"]["0"] > 0 and set(r["feasible_share_by_depth"]) >= {"0", "1"}
    assert r["failed_budget_infeasible"] is None or 0 <= r["failed_budget_infeasible"] <= 1


def test_a_gan_weighed_by_the_feasibility_model_trains_it_beside_its_epochs_and_plans_with_it(compose_cfg, tmp_path):
    import torch

    from gandi.learn.generators.weighted_draws import FEASIBILITY_CHECKPOINT, load_feasibility
    from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint

    args = [
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=bin_packing",
        "model=gandi",
        "model.family=gan",  # the paper's GANDI: a GAN whose generated candidates P_hat weighs
        "model.feasibility=true",
        "model.feasibility_candidates=4",
        "train.episodes=3",
        "train.max_epochs=2",
        "eval.repetitions=3",
        "eval.select_trials=2",
        "train.histograms=false",
        "planner.budget.max_samples=300",
        "eval.compare_uniform=false",
    ]
    r = run(compose_cfg(*args), tmp_path / "run")
    fit, checkpoints = r["training"]["feasibility"], tmp_path / "run" / "checkpoints"
    assert fit["n_draws"] == r["experience"]["n_draws"] and 0.5 < fit["auc"] <= 1, fit
    assert r["repetitions"] == 3 and (checkpoints / FEASIBILITY_CHECKPOINT).is_file()
    assert load_feasibility(checkpoints / "epoch_002.pt").module.net.spec.in_dim == 2  # the placement (x, y)
    plain = [a for a in args if not a.startswith("model.feasibility")]
    run(compose_cfg(*plain, "stage=train"), tmp_path / "plain")  # the ablation trains the same generator
    weights = [
        load_checkpoint(folder / "checkpoints" / "epoch_002.pt", GENERATOR_FORMAT)["generator"]
        for folder in (tmp_path / "run", tmp_path / "plain")
    ]
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert not (tmp_path / "plain" / "checkpoints" / FEASIBILITY_CHECKPOINT).exists()


def _forget(cache: Path, attribute: str) -> None:
    """Rewrite a cache's episodes without ``attribute`` (an older episode format), hashes updated."""
    import hashlib

    from gandi.plan.experience import Episode

    manifest = json.loads((cache / "manifest.json").read_text())
    for entry in manifest["episodes"]:
        path = cache / entry["file"]
        episode = Episode.from_file(path)
        setattr(episode, attribute, None)
        path.write_bytes(episode.to_bytes())
        entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (cache / "manifest.json").write_text(json.dumps(manifest))


def test_sir_with_the_feasibility_model_learns_from_every_draw_and_an_old_cache_is_refused(compose_cfg, tmp_path):
    import pytest
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from gandi.core.errors import ConfigError

    cache = tmp_path / "cache"
    args = [
        f"collect.cache_dir={cache}",
        "domain=bin_packing",
        "model=sir",
        "model.feasibility=true",
        "train.episodes=3",
        "eval.repetitions=4",
        "model.importance.max_epochs=50",
        "planner.budget.max_samples=300",
        "eval.compare_uniform=false",
    ]
    r = run(compose_cfg(*args), tmp_path / "run")
    fit = r["training"]["feasibility"]
    assert r["experience"]["n_draws"] == fit["n_draws"] > r["training"]["n_on_target"] + r["training"]["n_off_target"]
    assert 0.5 < fit["auc"] <= 1 and fit["log_loss"] < fit["log_loss_constant"]
    acc = EventAccumulator(str(tmp_path / "run" / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    assert {"feasibility/auc", "feasibility/log_loss", "val/loss_feasibility"} <= set(acc.Tags()["scalars"])
    assert acc.Scalars("feasibility/auc")[0].value == pytest.approx(fit["auc"], abs=1e-4)

    from gandi.diagnose.job import run as diagnose

    checkpoint = tmp_path / "run" / "checkpoints" / "sir.pt"
    diagnosed = diagnose(
        compose_cfg(*args, f"diagnose.checkpoint={checkpoint}", "diagnose.instances=2", "diagnose.max_depth=3"),
        tmp_path / "diagnose",
    )
    ranking = diagnosed["ranking"]  # the feasibility model's ranking at the rollout states, beside the ratio's
    assert set(ranking) == {"draws", "judged", "ratio", "feasibility", "product"} and 0 < ranking["draws"] <= 2 * 3 * 30
    assert ranking["feasibility"]["feasible_auc"] > 0.6, ranking

    cache = Path(r["experience"]["cache"])
    _forget(cache, "draws")  # the cache as it was before the draws
    with pytest.raises(ConfigError, match=rf"model.feasibility: .* cache {cache} .* recollect it"):
        run(compose_cfg(*args), tmp_path / "again")


def test_a_learned_base_proposal_trains_on_the_base_tries_and_is_refused_where_it_cannot_apply(compose_cfg, tmp_path):
    import pytest

    from gandi.core.errors import ConfigError
    from gandi.learn.ratio.resampling import RatioScorer

    args = [
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=stow",
        "domain.n_objects=4",
        "train.episodes=3",
        "eval.repetitions=2",
        "planner.budget.max_samples=300",
        "eval.compare_uniform=false",
    ]
    sir = ["model=sir", "model.importance.max_epochs=50"]
    r = run(compose_cfg(*args, *sir, "domain.base_proposal=learned"), tmp_path / "learned")
    manifest = json.loads((Path(r["experience"]["cache"]) / "manifest.json").read_text())
    tried = sum(e["n_base_tries"] for e in manifest["episodes"])
    assert r["training"]["base_reach"]["n_draws"] == tried > 0 and r["training"]["base_reach"]["auc"] is not None
    assert RatioScorer.from_checkpoint(tmp_path / "learned" / "checkpoints" / "sir.pt").base_reach is not None
    _forget(Path(r["experience"]["cache"]), "base_tries")  # the cache as episode format 2 wrote it
    refused = r"domain.base_proposal: learned learns from the bases .* cache .* recollect it"
    with pytest.raises(ConfigError, match=refused):
        run(compose_cfg(*args, *sir, "domain.base_proposal=learned"), tmp_path / "again")
    with pytest.raises(
        ConfigError, match="domain.base_proposal: learned orders sir's staged base search, and model=gan"
    ):
        run(compose_cfg(*args, "domain.base_proposal=learned", "model=gan"), tmp_path / "gan")
    with pytest.raises(ConfigError, match="domain.base_proposal: must be one of"):
        run(compose_cfg(*args, *sir, "domain.base_proposal=ranked"), tmp_path / "bad")

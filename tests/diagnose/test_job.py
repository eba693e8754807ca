"""gandi.diagnose.job: the command, composed and launched by Hydra, on the robot domains
(pybullet checking every action)."""

from __future__ import annotations

import pytest

# what every diagnostics.json holds: the dead-end issue's keys, the solver's verdict, the per-depth rows
DIAGNOSTICS_KEYS = (
    "dead_end_fraction_by_depth",
    "uniform_success_by_budget",
    "failed_budget_below_dead_ends",
    "failed_budget_infeasible_at_live",
    "off_on_ratio",
    "mean_tree_size",
    "uniform_success_rate",
    "solver",
    "by_depth",
)


def test_the_cli_diagnoses_bin_packing_with_a_learned_sampler(tmp_path, compose_cfg):
    """Hydra composes and launches gandi.diagnose; pybullet checks every placement; a GAN
    checkpoint trained by gandi.main's job (in this process: the command line under test is
    diagnose's) is diagnosed beside the uniform sampler. A second diagnosis into the same folder
    is refused (in this process; the one-line error of the command: tests/run/test_one_line_errors.py)."""
    import json

    from helpers.cli import ROOT, run_module

    from gandi.core.errors import ConfigError
    from gandi.diagnose.job import run as diagnose
    from gandi.run.job import run

    cache = f"collect.cache_dir={tmp_path / 'cache'}"
    trained = compose_cfg(
        cache,
        "model=gan",
        "train.episodes=2",
        "train.max_epochs=1",
        "eval.repetitions=1",
        "eval.select_trials=1",
        "eval.compare_uniform=false",
        "train.histograms=false",
    )
    run(trained, tmp_path / "train")
    checkpoint = next((tmp_path / "train" / "checkpoints").glob("epoch_*.pt"))
    run_module(
        "gandi.diagnose",
        f"hydra.run.dir={tmp_path / 'diag'}",
        cache,
        "model=gan",
        f"diagnose.checkpoint={checkpoint}",
        "diagnose.instances=2",
        "diagnose.max_depth=2",
        "diagnose.budgets=[100,500]",
        "planner.budget.max_samples=200",
        cwd=ROOT,
    )
    out = json.loads((tmp_path / "diag" / "diagnostics.json").read_text())
    for key in (*DIAGNOSTICS_KEYS, "uniform_instances", "learned"):
        assert key in out, key
    assert out["uniform_instances"] == 2 and len(out["dead_end_fraction_by_depth"]) <= 2
    assert [r["max_samples"] for r in out["uniform_success_by_budget"]] == [100, 200, 500]
    assert out["learned"]["model"] == "gan" and out["learned"]["instances"] == 2
    assert set(out["by_depth"]) == {"uniform", "gan"}
    assert "uniform success by budget" in (tmp_path / "diag" / "diagnose.log").read_text()
    assert (tmp_path / "diag" / "diagnostics.png").stat().st_size > 10_000
    with pytest.raises(ConfigError, match="diagnostics.json: exists"):  # the same folder again, in this process
        diagnose(compose_cfg(cache, "diagnose.instances=2"), tmp_path / "diag")


@pytest.mark.parametrize("domain, extra", [("stow", []), ("reconfiguration", ["planner=bfs"])])
def test_the_cli_diagnoses_stow_and_reconfiguration_with_the_dead_end_keys(tmp_path, domain, extra):
    """Hydra launches gandi.diagnose on the two other robot domains (pybullet checking every
    action); diagnostics.json has the dead-end issue's keys and the no-progress shares."""
    import json

    from helpers.cli import ROOT, run_module

    run_module(
        "gandi.diagnose",
        f"hydra.run.dir={tmp_path}",
        f"domain={domain}",
        *extra,
        "diagnose.instances=1",
        "diagnose.max_depth=2",
        "diagnose.draws_per_state=6",
        "diagnose.classify_per_state=2",
        "diagnose.solver_samples=60",
        "diagnose.budgets=[30,60]",
        "planner.budget.max_samples=60",
        f"collect.cache_dir={tmp_path / 'cache'}",
        cwd=ROOT,
    )
    out = json.loads((tmp_path / "diagnostics.json").read_text())
    for key in (*DIAGNOSTICS_KEYS, "no_progress_by_depth"):
        assert key in out, key
    assert out["domain"] == domain and out["uniform_instances"] == 1
    assert [r["max_samples"] for r in out["uniform_success_by_budget"]] == [30, 60]
    assert 1 <= len(out["no_progress_by_depth"]["uniform"]) <= 2

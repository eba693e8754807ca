"""The config boundary: training and evaluation take plain settings, so both run in a process
that never imports Hydra. How the composed config maps onto them: tests/config/test_settings.py."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from conftest import ROOT

NO_HYDRA = textwrap.dedent("""
    import sys
    from pathlib import Path
    import numpy as np
    from gandi.plan.data import ActionScaler, LabelledActions
    from gandi.evaluate.trials import TrialRunner, TrialSetup, summarize
    from gandi.learn.options import OptimSettings
    from gandi.learn.fitting import train_sampler
    from gandi.learn.options import ArchSettings
    from gandi.plan.search import Budget, PlannerSettings
    from gandi.learn.settings import LearnSettings, TrainSettings

    rng = np.random.default_rng(0)
    # on-target: omega-conditioned placements near the bin's left wall; off-target: anywhere
    contexts = np.tile([[5.0, 0.1]], (64, 1))
    on = np.column_stack([rng.uniform(-0.27, -0.15, 64), rng.uniform(0.0, 0.3, 64)])
    off = np.column_stack([rng.uniform(-0.27, 0.27, 64), rng.uniform(0.0, 0.3, 64)])
    data = LabelledActions(on, contexts, off, contexts)
    settings = LearnSettings("gandi", ArchSettings("dense", 4, (16,), (16,), (16,)),
                             OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None),
                             TrainSettings(max_epochs=2, checkpoint_every=1))
    workdir = Path(sys.argv[1])
    trained = train_sampler(settings, data, ActionScaler(np.array([-0.275, 0.0]), np.array([0.275, 0.3])),
                            workdir, logger=None)
    assert trained.info["epochs"] == 2 and trained.info["bootstrap_unique"] > 0
    domain = {"name": "bin_packing", "width": 0.55, "depth": 0.3, "n_obj_choices": [5],
              "size_min": [0.105], "size_max": [0.12], "context_shape": [2]}
    planner = PlannerSettings("dfs", 3, True, 0.5, Budget(max_samples=30))
    runner = TrialRunner(TrialSetup(domain, planner, run_seed=0, model="gandi"))
    trials = runner.run(str(workdir / "checkpoints" / "epoch_002.pt"), [1_000_000, 1_000_001])
    assert summarize(trials)["repetitions"] == 2 and all(t.sampled_actions > 0 for t in trials)
    assert not [m for m in sys.modules if m.split(".")[0] == "hydra"], "hydra was imported"
    print("ok")
""")


def test_training_and_evaluation_run_without_hydra(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", NO_HYDRA, str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().endswith("ok")

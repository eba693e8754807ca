"""The multirun report: jobs gathered against the sweep, the CSV, the plot data and the figures,
on fabricated sweep folders with a real (tiny) generator checkpoint and experience cache."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import torch
import yaml
from conftest import CONF
from matplotlib.collections import PathCollection
from matplotlib.colors import to_rgb

from gandi.core.plots import plt
from gandi.learn.generators.gan import GANModule
from gandi.learn.generators.generator import GeneratorSampler
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.training.callbacks import epoch_checkpoint_name
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, save_checkpoint
from gandi.plan.domains import domain_spec
from gandi.plan.experience import Episode, ExperienceCache
from gandi.report.command import main
from gandi.report.sample_figure import (
    N_SAMPLES,
    PANEL_WIDTH,
    SampleInstance,
    SamplePanel,
    choose_episode,
    draw_samples,
    job_domain,
    plotted_actions,
    root_context,
    sample_data,
    sample_layout,
)
from gandi.report.sweep_report import aggregate, csv_rows, sample_jobs, success_curves
from gandi.report.sweep_results import FinishedJob, ReportError, expected_jobs, gather
from gandi_tasks import bin_packing, reconfiguration
from gandi_tasks import stow as stow_domain
from gandi_tasks.bin_packing import BinPacking
from gandi_tasks.reconfiguration import Reconfiguration, solution_moves, unreachable_cells
from gandi_tasks.stow import Stow

ARCH = ArchSettings("dense", noise_dim=4, d_hidden=(16,), g_hidden=(16,), w_hidden=(16,))
OPTIM = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)
ACTION_LOW, ACTION_HIGH = [-0.5, 0.0], [0.5, 0.3]
OMEGA_5 = np.array([5.0, 0.07], dtype=np.float32)
OMEGA_6 = np.array([6.0, 0.09], dtype=np.float32)
SWEEP = ["domain=bin_packing", "model=uniform,gan,gandi", "train.episodes=10,20", "train.histograms=false"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BIN_PACKING_CFG = yaml.safe_load((CONF / "domain" / "bin_packing.yaml").read_text())


def write_generator_checkpoint(
    path: Path, low=ACTION_LOW, high=ACTION_HIGH, context_mean=(6.0, 0.08), context_std=(1.0, 0.01)
) -> None:
    """A tiny dense generator; its action box (low, high) and context shape (context_mean's) as given."""
    torch.manual_seed(0)
    shape = np.shape(context_mean)
    module = GANModule(ARCH.discriminator(len(low), shape), ARCH.generator(len(low), shape), OPTIM)
    meta = {
        "model": "gan",
        "action_low": list(low),
        "action_high": list(high),
        "context_mean": np.asarray(context_mean).tolist(),
        "context_std": np.asarray(context_std).tolist(),
    }
    save_checkpoint(path, {"epoch": 7, "global_step": 7, "meta": meta, **module.export_weights()}, GENERATOR_FORMAT)


def write_cache(root: Path, episodes: Sequence[Episode] | None = None) -> Path:
    """An experience cache written by ExperienceCache itself; by default two episodes, n_obj 6
    first so that the default omega has to be searched for. Returns the cache's folder."""
    if episodes is None:
        episodes = []
        for seed, omega, n_on in [(0, OMEGA_6, 6), (1, OMEGA_5, 5)]:
            rng = np.random.default_rng(seed)
            on = rng.uniform(ACTION_LOW, ACTION_HIGH, size=(n_on, 2))
            episodes.append(
                Episode(
                    seed,
                    omega,
                    np.zeros(0),
                    np.repeat(omega[None], n_on, 0),
                    on,
                    np.repeat(omega[None], 3, 0),
                    rng.uniform(ACTION_LOW, ACTION_HIGH, size=(3, 2)),
                )
            )
    cache = ExperienceCache(root, {"domain": root.name, "seed_start": 0})
    for episode in episodes:
        cache.add(episode, episode.seed)
    return cache.dir


def results(model: str, episodes: int, seed: int, rate: float, cache: Path) -> dict:
    r = {
        "domain": "bin_packing",
        "model": model,
        "episodes": episodes,
        "seed": seed,
        "success_rate": rate,
        "ci95_low": rate - 0.1,
        "ci95_high": rate + 0.1,
        "repetitions": 100,
        "ci_method": "wilson",
    }
    if model != "uniform":
        r.update(chosen_epoch=7, experience={"cache": str(cache), "episodes": episodes})
    return r


def write_job(sweep: Path, num: int, overrides: list[str], result: dict | None) -> Path:
    """A bin packing job folder as gandi.main leaves it (with config_resolved.yaml: the default bin)."""
    values = dict(o.split("=", 1) for o in overrides)
    job = sweep / f"{num}_bin_packing_{values['model']}_seed{values.get('seed', 0)}"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    config = {"domain": BIN_PACKING_CFG, "model": {"name": values["model"]}}
    (job / "config_resolved.yaml").write_text(yaml.safe_dump(config))
    (job / "main.log").write_text("")
    if result is not None:
        (job / "results.json").write_text(json.dumps(result))
        if result["model"] != "uniform":
            write_generator_checkpoint(job / "checkpoints" / epoch_checkpoint_name(result["chosen_epoch"]))
    return job


def first_panel_pixels(png: Path) -> tuple[int, int]:
    """(generated-sample pixels, on-target pixels) of a samples figure in its first model's
    column, left of the legends: pixels between white and tab:blue (the samples' alpha blends
    them over the white background), and tab:green ones."""
    image = matplotlib.image.imread(png)[..., :3]
    image = image[:, : int(PANEL_WIDTH * 120)]  # draw_samples draws at 120 dpi
    blue = np.array(to_rgb("tab:blue")) - 1.0
    share = ((image - 1.0) @ blue) / (blue @ blue)
    off_line = np.linalg.norm(image - (1.0 + share[..., None] * blue), axis=-1)
    green = np.linalg.norm(image - np.array(to_rgb("tab:green")), axis=-1)
    return int(np.sum((share > 0.3) & (off_line < 0.03))), int(np.sum(green < 0.03))


def scatter_sizes(ax) -> list[int]:
    """The number of points of each scatter in the axes, in drawing order."""
    return [len(c.get_offsets()) for c in ax.collections if isinstance(c, PathCollection)]


# success rates of the finished jobs; gandi/20 has a folder but no results.json, gan/10 no folder
RATES = {("uniform", 10): 0.5, ("uniform", 20): 0.5, ("gan", 20): 0.6, ("gandi", 10): 0.8}


@pytest.fixture
def sweep(tmp_path) -> Path:
    folder = tmp_path / "sweep"
    folder.mkdir()
    (folder / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"task": SWEEP}}}))
    cache = write_cache(tmp_path / "cache" / "bin_packing")
    num = 0
    for model in ("uniform", "gan", "gandi"):
        for episodes in (10, 20):
            overrides = ["domain=bin_packing", f"model={model}", f"train.episodes={episodes}", "train.histograms=False"]
            if (model, episodes) == ("gandi", 20):
                write_job(folder, num, overrides, None)
            elif (model, episodes) in RATES:
                write_job(folder, num, overrides, results(model, episodes, 0, RATES[model, episodes], cache))
            num += 1
    return folder


def test_failed_and_absent_jobs_are_named_and_the_rest_reported(sweep, tmp_path, capsys):
    out = tmp_path / "report"
    assert main([str(sweep), "--out", str(out)]) == 0
    missing = (out / "missing_jobs.txt").read_text()
    assert "model=gandi train.episodes=20  [5_bin_packing_gandi_seed0: no results.json" in missing
    assert "model=gan train.episodes=10  [no job folder]" in missing
    assert missing.count("[") == 2
    printed = capsys.readouterr().out
    assert "model=gan train.episodes=10  [no job folder]" in printed and str(out / "samples.png") in printed

    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["model"], r["episodes"]) for r in rows] == [
        ("uniform", "10"),
        ("uniform", "20"),
        ("gan", "20"),
        ("gandi", "10"),
    ]
    for r in rows:
        rate = RATES[r["model"], int(r["episodes"])]
        assert float(r["success_rate"]) == rate and float(r["ci95_low"]) == pytest.approx(rate - 0.1)
        assert float(r["ci95_high"]) == pytest.approx(rate + 0.1)
        assert (r["domain"], r["seed"], r["repetitions"]) == ("bin_packing", "0", "100")
        assert r["chosen_epoch"] == ("" if r["model"] == "uniform" else "7")
        assert (sweep / r["job"] / "results.json").is_file()

    data = (out / "success_rate.png").read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    samples, targets = first_panel_pixels(out / "samples.png")
    assert samples > 500 and targets > 40  # 1000 samples, 5-6 on-target placements
    assert "gandi" in (out / "summary.txt").read_text()


def test_the_report_goes_into_the_sweep_folder_by_default(sweep):
    assert main([str(sweep)]) == 0
    assert {"results.csv", "missing_jobs.txt", "summary.txt", "success_rate.png", "samples.png"} <= {
        p.name for p in sweep.iterdir()
    }


def test_the_expected_jobs_are_hydras_product_in_hydras_rendering(tmp_path):
    path = tmp_path / "multirun.yaml"
    record = {
        "hydra": {
            "sweeper": {"params": {"seed": "range(0,2)"}},
            "overrides": {"task": ["model=gan,gandi", "train.histograms=false"]},
        }
    }
    path.write_text(yaml.safe_dump(record))
    jobs = expected_jobs(path)
    assert [(j["model"], j["seed"]) for j in jobs] == [("gan", "0"), ("gandi", "0"), ("gan", "1"), ("gandi", "1")]
    assert {j["train.histograms"] for j in jobs} == {"False"}  # as Hydra writes it in .hydra/overrides.yaml


def test_the_uniform_line_spans_the_episode_range(sweep):
    curves = {c.model: c for c in success_curves(aggregate(csv_rows(gather(sweep).finished)))}
    uniform = curves["uniform"]
    assert curves["gandi"].x.tolist() == [10.0] and curves["gan"].x.tolist() == [20.0]
    assert uniform.x.tolist() == [10.0, 20.0]
    np.testing.assert_allclose(uniform.mean, [0.5, 0.5])
    np.testing.assert_allclose([uniform.low, uniform.high], [[0.4, 0.4], [0.6, 0.6]])


def test_seeds_are_averaged_with_a_band_over_their_intervals(tmp_path):
    """Also a folder without multirun.yaml: the job folders alone are reported."""
    cache = write_cache(tmp_path / "cache" / "bin_packing")
    sweep = tmp_path / "sweep"
    for seed, rate in enumerate([0.2, 0.4, 0.9]):
        write_job(sweep, seed, ["model=gan", "train.episodes=5", f"seed={seed}"], results("gan", 5, seed, rate, cache))
    write_job(sweep, 3, ["model=gan", "train.episodes=15", "seed=0"], results("gan", 15, 0, 0.7, cache))
    for seed in (0, 1):
        write_job(
            sweep, 4 + seed, ["model=uniform", f"seed={seed}"], results("uniform", None, seed, 0.3 + seed / 10, cache)
        )
    points = aggregate(csv_rows(gather(sweep).finished))
    by_key = {(p.model, p.episodes): p for p in points}
    gan5 = by_key["gan", 5]
    assert gan5.n_seeds == 3 and gan5.mean == pytest.approx(0.5)
    assert (gan5.low, gan5.high) == pytest.approx((0.1, 1.0))
    uniform = {c.model: c for c in success_curves(points)}["uniform"]
    assert uniform.x.tolist() == [5.0, 15.0] and uniform.max_seeds == 2
    np.testing.assert_allclose(uniform.mean, [0.35, 0.35])
    np.testing.assert_allclose([uniform.low[0], uniform.high[0]], [0.2, 0.5])


def test_without_gan_or_gandi_the_samples_figure_is_skipped(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    write_job(sweep, 0, ["model=uniform"], results("uniform", None, 0, 0.5, tmp_path))
    assert main([str(sweep)]) == 0
    assert "samples.png skipped" in capsys.readouterr().out
    assert (sweep / "success_rate.png").is_file() and not (sweep / "samples.png").exists()


def test_a_folder_that_is_not_a_multirun_is_named(tmp_path, capsys):
    with pytest.raises(ReportError, match=f"{tmp_path}: not a multirun folder"):
        gather(tmp_path)
    assert main([str(tmp_path)]) == 1
    assert str(tmp_path) in capsys.readouterr().err


def test_results_without_a_success_rate_name_the_file(tmp_path):
    job = write_job(tmp_path, 0, ["model=uniform"], None)
    (job / "results.json").write_text(json.dumps({"domain": "toy_gmm", "model": "uniform", "seed": 0}))
    with pytest.raises(ReportError, match=str(job / "results.json")):
        gather(tmp_path)


def test_bin_packing_samples_are_for_the_root_context_of_an_n_obj_episode(sweep):
    """Needs BinPacking.sample_layout (its layout prefers the n_obj episode and draws the bin)."""
    jobs = sample_jobs(gather(sweep).finished, None, print)
    instance, panels = sample_data(jobs, n_obj=5)
    assert instance.episode.seed == 1 and instance.domain == "bin_packing"
    np.testing.assert_array_equal(instance.context, OMEGA_5)  # bin packing's context is omega
    for panel in panels:
        assert panel.samples.shape == (1000, 2)
        np.testing.assert_array_equal(panel.targets, instance.episode.on_actions)
    assert sample_data(jobs, n_obj=5, episode_seed=0)[0].episode.seed == 0  # the seed overrides n_obj

    fig = draw_samples(instance, panels)
    try:
        axes = fig.get_axes()
        assert len(axes) == len(panels) == 2
        for ax, panel in zip(axes, panels):
            assert ax.get_title().endswith(": placements")
            assert scatter_sizes(ax) == [N_SAMPLES, len(panel.targets)]
            assert ax.get_xlim() == pytest.approx(bin_packing.sample_layout(BinPacking()).views[0].limits[0])
            assert len(ax.patches) == 4  # the placement region and three walls
        assert "n_obj 5" in fig.get_suptitle()
    finally:
        plt.close(fig)


def test_a_job_without_a_config_gets_the_generic_layout_and_the_first_episode(sweep):
    for config in sweep.glob("*/config_resolved.yaml"):
        config.unlink()
    jobs = sample_jobs(gather(sweep).finished, None, print)
    assert all(job_domain(job) is None for job in jobs.values())
    instance, panels = sample_data(jobs, n_obj=5)
    assert instance.planning is None and instance.episode.seed == 0  # no layout prefers the n_obj episode
    fig = draw_samples(instance, panels)
    try:
        for ax, panel in zip(fig.get_axes(), panels, strict=True):
            assert ax.get_title().endswith(": action 0 against 1") and not ax.patches  # no scene
            assert scatter_sizes(ax) == [N_SAMPLES, len(panel.targets)]
            assert ax.get_xlim() == pytest.approx((panel.low[0], panel.high[0]))  # the checkpoint's action box
    finally:
        plt.close(fig)


def test_a_corrupted_episode_file_is_refused_by_name(sweep):
    jobs = sample_jobs(gather(sweep).finished, None, print)
    cache = Path(next(iter(jobs.values())).results["experience"]["cache"])
    episode_file = sorted(cache.glob("episode_*.npz"))[0]
    episode_file.write_bytes(episode_file.read_bytes()[:-8] + b"\0" * 8)  # same size, other bytes
    with pytest.raises(ReportError, match=f"{episode_file.name}.*do not match the manifest"):
        sample_data(jobs, n_obj=5)


# ---------------------------------------------------------------- reconfiguration: 3-column actions, (6, 2) contexts

RC_LOW, RC_HIGH = [-0.35, 0.0], [0.35, 0.4]
RC_TARGET = (0.0, 0.365)


def reconfiguration_episode(seed: int) -> Episode:
    """Five obstacles and the target; a 2-move solution (obstacle 1, then obstacle 3), each move
    sampled in the state before it (so the second on-target context differs from the first)."""
    rng = np.random.default_rng(seed)
    s0 = np.column_stack([np.linspace(-0.3, 0.3, 5), rng.uniform(0.05, 0.3, 5)])
    on_actions = np.array([[1.0, -0.25, 0.1], [3.0, 0.25, 0.2]])
    s1 = s0.copy()
    s1[1] = on_actions[0, 1:]
    with_target = lambda s: np.vstack([s, RC_TARGET]).astype(np.float32)  # noqa: E731
    on_contexts = np.stack([with_target(s0), with_target(s1)])
    off_actions = np.column_stack([rng.integers(0, 5, 4).astype(float), rng.uniform(RC_LOW, RC_HIGH, (4, 2))])
    off_contexts = np.repeat(with_target(s0)[None], 4, 0)
    omega = np.vstack([s0, RC_TARGET]).ravel()
    return Episode(seed, omega, s0.ravel(), on_contexts, on_actions, off_contexts, off_actions)


@pytest.fixture
def reconfiguration_sweep(tmp_path) -> Path:
    cache = write_cache(tmp_path / "cache" / "reconfiguration", [reconfiguration_episode(seed) for seed in (3, 4)])
    sweep = tmp_path / "sweep"
    domain_cfg = {"name": "reconfiguration", "min_blockers": 2, "context_shape": [6, 2]}
    for num, model in enumerate(("gan", "gandi")):
        job = sweep / f"{num}_reconfiguration_{model}_ep10_seed0"
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([f"model={model}", "train.episodes=10"]))
        (job / "config_resolved.yaml").write_text(yaml.safe_dump({"domain": domain_cfg, "model": {"name": model}}))
        r = {**results(model, 10, 0, 0.5, cache), "domain": "reconfiguration"}
        (job / "results.json").write_text(json.dumps(r))
        write_generator_checkpoint(
            job / "checkpoints" / epoch_checkpoint_name(7), RC_LOW, RC_HIGH, np.full((6, 2), 0.2), np.full((6, 2), 0.1)
        )
    return sweep


def test_reconfiguration_samples_use_the_root_context_and_the_placement_columns(reconfiguration_sweep, tmp_path):
    out = tmp_path / "report"
    assert main([str(reconfiguration_sweep), "--out", str(out), "--episode-seed", "4"]) == 0
    samples, targets = first_panel_pixels(out / "samples.png")
    assert samples > 500 and targets > 20  # 1000 samples, the solution's two placements

    jobs = sample_jobs(gather(reconfiguration_sweep).finished, None, print)
    instance, panels = sample_data(jobs, episode_seed=4)
    episode = reconfiguration_episode(4)
    assert instance.episode.seed == 4
    np.testing.assert_array_equal(instance.context, episode.on_contexts[0])  # the initial state, with the target
    np.testing.assert_array_equal(instance.context.ravel(), episode.omega.astype(np.float32))
    assert [p.model for p in panels] == ["gan", "gandi"]
    for panel in panels:
        np.testing.assert_array_equal(panel.targets, episode.on_actions[:, 1:])  # the choice column dropped
        sampler = GeneratorSampler.from_checkpoint(panel.job.folder / "checkpoints" / epoch_checkpoint_name(7))
        at_root = sampler.sample(episode.on_contexts[0], 1000, np.random.default_rng(0))
        np.testing.assert_array_equal(panel.samples, at_root)
        later = sampler.sample(episode.on_contexts[1], 1000, np.random.default_rng(0))
        assert not np.allclose(panel.samples, later)  # the context matters, so the check above can fail
        assert np.all((panel.samples >= RC_LOW) & (panel.samples <= RC_HIGH))
    assert sample_data(jobs)[0].episode.seed == 3  # by default: the cache's first episode


def test_the_root_context_is_the_first_on_target_context():
    episode = reconfiguration_episode(0)
    np.testing.assert_array_equal(root_context(episode, Path("cache")), episode.on_contexts[0])
    empty = Episode(
        5,
        episode.omega,
        episode.s0,
        episode.on_contexts[:0],
        episode.on_actions[:0],
        episode.off_contexts,
        episode.off_actions,
    )
    with pytest.raises(ReportError, match="seed 5 has no on-target actions"):
        root_context(empty, Path("cache"))


def test_the_plotted_columns_are_the_generators():
    actions = np.array([[2.0, 0.1, 0.2], [0.0, -0.1, 0.3]])
    np.testing.assert_array_equal(plotted_actions(actions, 2, Reconfiguration()), actions[:, 1:])
    np.testing.assert_array_equal(plotted_actions(actions, 2, None), actions[:, 1:])  # no domain: the last columns
    np.testing.assert_array_equal(plotted_actions(actions[:, 1:], 2, BinPacking()), actions[:, 1:])
    with pytest.raises(ReportError, match="3 columns; the generator's 4"):
        plotted_actions(actions, 4, None)
    with pytest.raises(ReportError, match="domain bin_packing"):
        plotted_actions(actions, 2, BinPacking())  # bin packing learns every column: 3 != 2


def test_the_episode_is_chosen_by_seed_or_by_the_layouts_preference():
    bins = [
        Episode(
            s, np.array([n, 0.07]), np.zeros(0), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((0, 2)), np.zeros((0, 2))
        )
        for s, n in ((10, 6), (11, 5), (12, 5))
    ]
    prefer_episode = bin_packing.sample_layout(BinPacking()).prefer_episode
    n_obj = lambda n: lambda omega: prefer_episode(omega, n)  # noqa: E731
    assert choose_episode(bins, n_obj(5), None, Path("c")).seed == 11
    assert choose_episode(bins, n_obj(8), None, Path("c")).seed == 10  # none with 8: the first
    assert choose_episode(bins, None, None, Path("c")).seed == 10  # no preference: the first
    assert choose_episode(bins, n_obj(5), 12, Path("c")).seed == 12
    assert reconfiguration.sample_layout(Reconfiguration()).prefer_episode is None
    assert stow_domain.sample_layout(Stow()).prefer_episode is None
    with pytest.raises(ReportError, match="no episode with seed 99; the cache holds seeds 10, 11, 12"):
        choose_episode(bins, None, 99, Path("c"))


def test_the_domain_layouts_and_a_plain_scatter_without_one():
    stow = stow_domain.sample_layout(Stow())
    assert [v.columns for v in stow.views] == [(0, 1), (2, 3)]
    assert [v.labels for v in stow.views] == [("x [m]", "y [m]"), ("base x [m]", "base y [m]")]
    assert all(v.scene is not None for v in stow.views)
    layout = reconfiguration.sample_layout(Reconfiguration())
    assert [v.columns for v in layout.views] == [(0, 1)] and layout.views[0].scene is not None
    for planning in (None, Stow()):  # no domain (no config_resolved.yaml), or too few columns for stow's layout
        generic = sample_layout(planning, 3)
        assert [v.columns for v in generic.views] == [(0, 1), (1, 2)] and all(v.scene is None for v in generic.views)


def test_the_domains_are_laid_out_by_their_specs():
    """Needs the specs of BinPacking, Stow and Reconfiguration to name their layouts, built from the domain's values."""
    for planning, layout, action_dim in (
        (BinPacking.wide(), bin_packing.sample_layout(BinPacking.wide()), 2),
        (Stow(), stow_domain.sample_layout(Stow()), 4),
        (Reconfiguration(), reconfiguration.sample_layout(Reconfiguration()), 2),
    ):
        assert domain_spec(planning.name).layout is not None
        offered = sample_layout(planning, action_dim)
        assert [(v.title, v.columns, v.limits) for v in offered.views] == [
            (v.title, v.columns, v.limits) for v in layout.views
        ], planning.name
        assert offered.drawn is None, planning.name  # actions are drawn as generated


def test_stows_relative_frame_is_drawn_with_its_absolute_base():
    relative = np.array([[0.1, 0.2, 0.5, -np.pi / 2], [-0.3, 0.1, 0.8, -np.pi]])
    drawn = domain_spec("stow").layout(Stow(base_frame="relative")).drawn
    assert drawn is not None
    np.testing.assert_allclose(drawn(relative), [[0.1, 0.2, 0.1, -0.3], [-0.3, 0.1, -1.1, 0.1]], atol=1e-12)


def test_the_bin_packing_layout_draws_the_jobs_bin():
    wide, default = (bin_packing.sample_layout(d).views[0].limits for d in (BinPacking.wide(), BinPacking()))
    assert wide[0][1] - wide[0][0] == pytest.approx(default[0][1] - default[0][0] + 1.0 - 0.55)
    assert wide[1] == default[1]


def test_the_stow_layout_draws_bins_bases_and_the_reach_note(tmp_path):
    rng = np.random.default_rng(0)
    obstacles = np.column_stack([rng.uniform(-0.65, 0.65, 10), rng.uniform(0.03, 0.27, 10)]).astype(np.float32)
    on = np.column_stack(
        [rng.uniform(-0.6, 0.6, 8), rng.uniform(0.05, 0.25, 8), rng.uniform(-0.6, 0.6, 8), rng.uniform(-1.0, -0.4, 8)]
    )
    episode = Episode(
        7, obstacles.ravel(), np.zeros(0), np.repeat(obstacles[None], 8, 0), on, np.zeros((0, 10, 2)), np.zeros((0, 4))
    )
    instance = SampleInstance("stow", episode, obstacles, on, Stow())
    job = FinishedJob(tmp_path, {}, {"episodes": 10, "chosen_epoch": 7})
    panel = SamplePanel(
        "gan",
        job,
        rng.uniform(Stow.action_low, Stow.action_high, (N_SAMPLES, 4)),
        on,
        Stow.action_low,
        Stow.action_high,
    )
    fig = draw_samples(instance, [panel], stow_domain.sample_layout(Stow()))
    try:
        placements, bases = fig.get_axes()
        assert placements.get_title().endswith(": object placements")
        assert "of the bases within IK reach of their placement" in bases.get_title()
        for ax in (placements, bases):
            assert scatter_sizes(ax) == [N_SAMPLES, 8]
            assert len(ax.patches) >= 3 * 4 + 10  # three bins of a region and three walls, ten obstacles
        assert "10 obstacles" in fig.get_suptitle()
    finally:
        plt.close(fig)


def test_the_solution_moves_start_where_the_moved_obstacle_stands():
    episode = reconfiguration_episode(1)
    moves = solution_moves(episode.on_contexts, episode.on_actions)
    np.testing.assert_allclose(moves[0], [episode.on_contexts[0][1], [-0.25, 0.1]])
    np.testing.assert_allclose(moves[1], [episode.on_contexts[1][3], [0.25, 0.2]])


def test_the_unreachable_region_is_the_back_corners_of_the_empty_bin():
    """The domain's arm check on the grid (tasks/reconfiguration.py: back-left and back-right
    corners unreachable, the front middle reachable)."""
    cells = unreachable_cells()
    x_edges, y_edges, mask = cells.x_edges, cells.y_edges, cells.mask
    assert mask.shape == (len(y_edges) - 1, len(x_edges) - 1)
    cell = lambda x, y: mask[np.searchsorted(y_edges, y) - 1, np.searchsorted(x_edges, x) - 1]  # noqa: E731
    assert cell(-0.3, 0.37) and cell(0.3, 0.37)
    assert not cell(0.0, 0.1) and not cell(-0.1, 0.3)
    assert 0.05 < mask.mean() < 0.35


def test_selection_noise_ranks_and_correlates():
    from gandi.report.selection_noise import ranks, selection_text, spearman

    assert ranks([3.0, 1.0, 3.0, 2.0]).tolist() == [3.5, 1.0, 3.5, 2.0]
    assert spearman([1, 2, 3, 4], [10, 20, 30, 45]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert spearman([1, 1, 1], [1, 2, 3]) is None
    results = [
        {
            "model": "gandi",
            "episodes": 20,
            "seed": s,
            "chosen_epoch": 10,
            "selection": {"10": score},
            "success_rate": rate,
        }
        for s, (score, rate) in enumerate([(0.2, 0.1), (0.5, 0.3), (0.9, 0.4)])
    ]
    results.append({"model": "uniform", "episodes": 20, "seed": 0, "success_rate": 0.5})  # no selection: left out
    text = selection_text(results)
    assert "all learned" in text and "+1.00" in text and "+0.27" in text  # mean optimism (0.3 + 0.2 + 0.5) / 3


def test_the_anytime_figure_shows_the_most_episodes_and_the_untrained_jobs(tmp_path):
    from gandi.report.anytime_figure import anytime_figure
    from gandi.report.sweep_report import MODEL_COLOURS, anytime_curves

    curve = {"samples": [[100, 0.2], [200, 0.5]], "checks": [[50, 0.1], [400, 0.5]], "seconds": [[0.1, 0.3]]}

    def job(model, episodes, with_curve=True):
        results = {"model": model, "episodes": episodes, **({"success_by_budget": curve} if with_curve else {})}
        return FinishedJob(tmp_path / f"{model}{episodes}", {}, results)

    notes: list[str] = []
    jobs = [job("gandi", 10), job("sir", 20), job("gandi", 20), job("uniform", None), job("gan", 20, False)]
    picked = anytime_curves(jobs, None, notes.append)
    assert [model for model, _ in picked] == ["uniform", "gandi", "sir"]  # the registry's order, 20 episodes
    assert notes == ["anytime.png: 1 job(s) predate success_by_budget; left out"]
    assert [m for m, _ in anytime_curves(jobs, 10, notes.append)] == ["uniform", "gandi"]
    fig = anytime_figure(picked, MODEL_COLOURS, "bin_packing")
    axes = fig.axes
    assert [ax.get_xlabel() for ax in axes] == [
        "sampled actions",
        "arm checks (IK + collision)",
        "CPU seconds",
        "wall-clock seconds",
    ]
    (line, *_) = axes[0].get_lines()
    assert list(line.get_xdata()) == [0.0, 100, 200] and list(line.get_ydata()) == [0.0, 0.2, 0.5]
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["uniform", "gandi", "sir"]
    plt.close(fig)

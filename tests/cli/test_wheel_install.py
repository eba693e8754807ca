"""Installable anywhere: a regular (non-editable) wheel carries the Hydra configs of conf/, and
the CLI composes them from a folder that is not the repository."""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
CONF_PACKAGE = "gandi_conf"  # the importable name conf/ is installed under (pyproject.toml)


def run(*args: str, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``args`` in a subprocess; fails the test with its output if it fails."""
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from a copy of the source tree."""
    # A copy, so that a stale build/lib left in the repository by an earlier build (setuptools
    # reuses it, and puts whatever it holds into the wheel) cannot make a broken wheel pass.
    src = tmp_path_factory.mktemp("src") / "gandi"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".git", ".venv*", "outputs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache"
        ),
    )
    out = tmp_path_factory.mktemp("wheel")
    run(
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "--no-deps",
        "--no-build-isolation",
        "-q",
        "-w",
        str(out),
        str(src),
        cwd=out,
    )
    (built,) = out.glob("gandi-*.whl")
    return built


@pytest.fixture(scope="module")
def target(wheel, tmp_path_factory) -> Path:
    """The wheel installed, without its dependencies, into a folder of its own."""
    site_dir = tmp_path_factory.mktemp("site")
    run(sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site_dir), str(wheel), cwd=site_dir)
    return site_dir


def python_from(target: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python <args>`` that imports the project from ``target`` only.

    The editable install of the current environment is a meta-path finder installed by a .pth
    file; it would still find gandi (and the source conf/) for whatever the target lacks. -S skips
    site, hence all .pth files; the dependencies come from this interpreter's site-packages, put
    on PYTHONPATH after the target."""
    paths = [str(target), *site.getsitepackages()]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths), "HYDRA_FULL_ERROR": "1"}
    return run(sys.executable, "-S", *args, cwd=cwd, env=env)


def test_the_wheel_ships_every_config(wheel):
    expected = {f"{CONF_PACKAGE}/{p.relative_to(CONF).as_posix()}" for p in CONF.rglob("*.yaml")}
    assert len(expected) > 20 and f"{CONF_PACKAGE}/hydra/launcher/slurm.yaml" in expected
    with zipfile.ZipFile(wheel) as whl:
        names = set(whl.namelist())
    assert expected <= names, sorted(expected - names)


def test_the_installed_package_comes_from_the_target(target, tmp_path):
    proc = python_from(
        target,
        "-c",
        f"import gandi, gandi_tasks, {CONF_PACKAGE} as c, importlib.util as u; "
        "print(gandi.__file__); print(gandi_tasks.__file__); print(c.__file__); "
        "print(u.find_spec('tasks'))",
        cwd=tmp_path,
    )
    *files, tasks_spec = proc.stdout.split()
    assert len(files) == 3 and all(Path(f).is_relative_to(target) for f in files), proc.stdout
    assert tasks_spec == "None", "the domains install as gandi_tasks, not under the generic name tasks"


@pytest.mark.parametrize(
    "script, says", [("gandi", "python -m gandi.main"), ("gandi-diagnose", "diagnose"), ("gandi-report", "multirun")]
)
def test_the_console_scripts_answer_help(target, tmp_path, script, says):
    proc = run(
        str(target / "bin" / script),
        "--help",
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(target), *site.getsitepackages()])},
    )
    assert says in proc.stdout, proc.stdout


@pytest.mark.parametrize("module", ["gandi.main", "gandi.diagnose"])
def test_the_installed_cli_composes_the_config(target, tmp_path, module):
    proc = python_from(target, "-m", module, "--cfg", "job", cwd=tmp_path)
    assert "domain:" in proc.stdout and "name: bin_packing" in proc.stdout and "model:" in proc.stdout, proc.stdout
    assert not ROOT.is_relative_to(tmp_path) and not tmp_path.is_relative_to(ROOT)


def test_runs_still_go_under_the_working_folder(target, tmp_path):
    small = [
        "domain=toy_gmm",
        "train.max_epochs=1",
        "model.importance.max_epochs=50",  # the folder is the point here, not the ratio
        "eval.n_samples=100",
        "eval.ratio_points=100",
    ]
    python_from(target, "-m", "gandi.main", *small, cwd=tmp_path)
    # hydra.run.dir is relative: to the cwd, not to where the configs were installed
    (results,) = tmp_path.glob("outputs/runs/*/*_toy_gmm_gandi_seed0/results.json")
    assert {p.name for p in tmp_path.iterdir()} == {"outputs"}
    assert not any(target.rglob("results.json"))

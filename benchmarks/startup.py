"""Start-up times of the command lines: ``--help`` of gandi, gandi.diagnose and gandi.report
(none loads torch, pybullet or matplotlib), three refusals of bad input (a bad value and a
missing option of a group, Hydra's own error, exit 2; the report on a missing folder, exit 1),
and for comparison the import of what a run loads. Each is the best of ``--repeats`` fresh
processes, in seconds.

    python benchmarks/startup.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

COMMANDS = {
    "python -m gandi.main --help": [sys.executable, "-m", "gandi.main", "--help"],
    "python -m gandi.main train.episodes=-1 (refused)": [sys.executable, "-m", "gandi.main", "train.episodes=-1"],
    "python -m gandi.main model=nosuch (Hydra's, refused)": [sys.executable, "-m", "gandi.main", "model=nosuch"],
    "gandi-report on a missing folder (exit 1)": [sys.executable, "-m", "gandi.report", "/no/such/folder"],
    "python -m gandi.diagnose --help": [sys.executable, "-m", "gandi.diagnose", "--help"],
    "python -m gandi.report --help": [sys.executable, "-m", "gandi.report", "--help"],
    "import gandi.run.job (a run's code)": [sys.executable, "-c", "import gandi.run.job"],
    "import gandi.diagnose.job (pybullet too)": [sys.executable, "-c", "import gandi.diagnose.job"],
}


def best_of(command: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(command, capture_output=True)  # the refusals exit non-zero
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for name, command in COMMANDS.items():
        print(f"{name:45s} {best_of(command, args.repeats):6.2f} s", flush=True)


if __name__ == "__main__":
    main()

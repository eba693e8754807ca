"""The report's command line (``python -m gandi.report``, the ``gandi-report`` script), apart
from the report itself so that ``--help`` loads neither matplotlib nor torch."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

DESCRIPTION = (
    "Report on a Hydra multirun: python -m gandi.report <multirun folder> (a planning domain's, "
    "or the toy's: gandi.report.sweep_report, gandi.report.toy_report); several sweep or run "
    "folders give one report across them (--out names where)."
)


def report_parser(description: str = DESCRIPTION) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m gandi.report", description=description)
    parser.add_argument(
        "folders",
        type=Path,
        nargs="*",
        metavar="FOLDER",
        help="sweep folders (multirun.yaml and job folders) or run folders (results.json); several need --out",
    )
    parser.add_argument(
        "--markdown",
        type=Path,
        nargs="+",
        metavar="PAGE",
        help="instead: regenerate the tables marked in these markdown pages from their CSVs (gandi.report.markdown)",
    )
    parser.add_argument("--check", action="store_true", help="with --markdown: only name the stale pages (exit 1)")
    parser.add_argument(
        "--out", type=Path, default=None, help="where to write the report (default: the one sweep folder)"
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="samples.png and anytime.png: the jobs with this many episodes (default: the most)",
    )
    parser.add_argument(
        "--against",
        default=None,
        metavar="SAMPLER",
        help="also pair each learned sampler with this one's run on the same dataset (as paired.csv names "
        "samplers, e.g. 'sir/state model.feasibility=false'): against.csv, against_runs.csv, against.txt",
    )
    parser.add_argument(
        "--keep-runs",
        type=Path,
        default=None,
        metavar="DIR",
        help="also keep every finished run's cited files (results.json, trials.csv, provenance) under "
        "DIR/<run id>/, e.g. docs/results/runs (gandi.report.run_files)",
    )
    parser.add_argument(
        "--n-obj",
        type=int,
        default=5,
        help="samples.png, bin packing: the first episode with this many objects (default 5)",
    )
    parser.add_argument(
        "--episode-seed",
        type=int,
        default=None,
        help="samples.png: the instance of the experience-cache episode with this seed (default: "
        "bin packing as --n-obj says, other domains the cache's first episode)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The report (or ``--markdown``'s tables) for the command line ``argv``; its exit status."""
    parser = report_parser()
    args = parser.parse_args(argv)  # --help and bad arguments end here, before matplotlib and torch load
    missing = next((folder for folder in args.folders if not folder.is_dir()), None)
    if missing is not None:  # refused before the report's modules load (gandi.report.sweep_results says the same)
        print(f"error: {missing}: no such folder", file=sys.stderr)
        return 1
    from gandi.core.errors import CheckpointError
    from gandi.plan.outcomes import OutcomesError
    from gandi.report.run_files import RunFilesError
    from gandi.report.sweep_report import refresh_markdown, write_report
    from gandi.report.sweep_results import ReportError

    if args.markdown:
        return refresh_markdown(args.markdown, args.check)
    if not args.folders:
        parser.error("give the sweep folder, or --markdown PAGE...")
    if len(args.folders) > 1 and args.out is None:
        parser.error("--out: several folders make one report, so say where it goes")
    try:
        written = write_report(
            args.folders,
            args.out,
            args.episodes,
            args.n_obj,
            episode_seed=args.episode_seed,
            against=args.against,
            keep_runs=args.keep_runs,
        )
    except (ReportError, CheckpointError, OutcomesError, RunFilesError) as e:  # ExperienceError: a CheckpointError
        print(f"error: {e}", file=sys.stderr)
        return 1
    print("wrote:\n" + "\n".join(f"  {p}" for p in written))
    return 0


def cli() -> None:
    """The ``gandi-report`` console script, as ``python -m gandi.report``."""
    sys.exit(main())

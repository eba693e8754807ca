"""``python -m gandi.diagnose`` (the ``gandi-diagnose`` script): measure a planning domain's search
regime on held-out instances.

Same config groups as ``gandi.main``; writes ``diagnostics.json`` into the run folder and a
table to the log. The package: ``settings`` (what to measure), ``anatomy`` (the counts of one
search tree and of the rollout states), ``measure`` (instance by instance, then the results),
``table`` (the log's summary), ``job`` (a run folder's diagnostics, with a learned sampler's
checkpoint) and ``diagnose`` (the Hydra entry point). What it measures (keys of diagnostics.json):

- ``dead_end_fraction_by_depth[d]``: at states reached by random uniform rollouts (each step
  takes a random feasible, solvable child, so every rollout state is live), the share of
  feasible uniform actions whose next state is a dead end (``gandi.plan.solvability``). Depth d is
  the number of actions taken before the state (d = 0: the first action). Also per depth: the
  uniform sampler's feasible share and its no-progress share (successors whose heuristic
  equals the parent's: reconfiguration's stand-in where dead ends do not exist).
- ``uniform_success_by_budget``: one search per instance at the largest budget gives the
  success at every smaller count budget exactly (a count-budgeted search is a prefix of a
  longer one with the same rng).
- At the configured budget (the evaluation's searches, rng seeded as the evaluator seeds
  them): ``uniform_success_rate``, ``off_on_ratio`` (pooled n_off / n_on over successful
  searches, the training data's split) and ``mean_tree_size``, and the failure anatomy of
  failed searches: the share of their sampled actions spent at dead-end states
  (``failed_budget_below_dead_ends``), infeasible at live states
  (``failed_budget_infeasible_at_live``) and feasible at live states
  (``failed_budget_feasible_at_live``).
- With ``diagnose.checkpoint`` (a learned sampler's ``epoch_XXX.pt``, or sir's ``sir.pt``): the same search
  anatomy for it (``learned``), and per depth, at the same rollout states, the share of its
  samples that are feasible and the share of those that are dead ends, beside uniform's.
  ``no_progress_by_depth`` holds each sampler's no-progress share per depth side by side.
"""

from collections.abc import Callable

from gandi.run.cli import launch


def _main() -> Callable[[], object]:
    from gandi.diagnose.diagnose import main  # torch and pybullet: not imported to print --help

    return main


def cli() -> None:
    """The ``gandi-diagnose`` console script, as ``python -m gandi.diagnose``."""
    launch(_main)

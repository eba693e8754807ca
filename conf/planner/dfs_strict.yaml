# Algorithm 1, strict depth-first (the earlier planner; bin_packing_wide's and stow's
# recorded numbers used it): the deepest node always pops first, so a reconsidered node is
# re-expanded until it yields a child and the search never returns to a shallower node.
policy: dfs_strict
k: 3                      # actions sampled per expansion
reconsider: true          # push the popped node back (probabilistic completeness)
reconsider_penalty: 0.0   # ignored by dfs_strict
budget:
  seconds: ${oc.select:domain.budget.seconds,null}
  max_samples: ${oc.select:domain.budget.max_samples,null}
  max_expansions: ${oc.select:domain.budget.max_expansions,null}
  max_checks: ${oc.select:domain.budget.max_checks,null}
  clock: cpu              # what seconds counts: cpu (the searching thread's CPU time) or wall

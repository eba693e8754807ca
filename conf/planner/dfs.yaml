# Algorithm 1, depth-first with backtracking (the paper's planner for bin packing and stow):
# deepest node first, plus reconsider_penalty per earlier expansion of a node, so a node that
# keeps failing falls behind shallower ones. Budget defaults come from the domain config.
policy: dfs
k: 3                      # actions sampled per expansion
reconsider: true          # push the popped node back (probabilistic completeness)
reconsider_penalty: ${oc.select:domain.reconsider_penalty,1.0}  # depth levels a node loses per earlier expansion (0: never backtracks); the domain may calibrate it
budget:
  seconds: ${oc.select:domain.budget.seconds,null}
  max_samples: ${oc.select:domain.budget.max_samples,null}
  max_expansions: ${oc.select:domain.budget.max_expansions,null}
  max_checks: ${oc.select:domain.budget.max_checks,null}
  clock: cpu              # what seconds counts: cpu (the searching thread's CPU time) or wall

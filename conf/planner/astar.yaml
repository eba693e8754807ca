# Algorithm 1 with the astar queue policy; the budget defaults come from the domain config.
policy: astar
k: 3                      # actions sampled per expansion
reconsider: true          # push the popped node back (probabilistic completeness)
reconsider_penalty: 1.0  # added to greedy/A* keys per earlier expansion of a node
budget:
  seconds: ${oc.select:domain.budget.seconds,null}
  max_samples: ${oc.select:domain.budget.max_samples,null}
  max_expansions: ${oc.select:domain.budget.max_expansions,null}
  max_checks: ${oc.select:domain.budget.max_checks,null}
  clock: cpu              # what seconds counts: cpu (the searching thread's CPU time) or wall
